"""Speed suite ``features``: audio feature extraction per stream, as a multiple of real time.

Measured on one core (BLAS/numba/torch threads limited to 1) on procedural speech-like
audio: offline whole-file extraction at 48 kHz and 16 kHz, streaming in 1/30 s chunks (the
per-frame cadence of the runtime), and, in the same run, the baseline a plain librosa
pipeline gives when it recomputes a 5 s window every second. Real-time factors are reported
from wall-clock medians and from process CPU time: on a shared machine the CPU-time figure
is the better estimate of what one free core delivers.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from proact.audio.layout import HOP, N_MFCC, SR, TEMPO_WIN
from proact.audio.offline import extract_features
from proact.audio.resample import resample
from proact.audio.streaming import StreamingFeatureExtractor
from proact.cli import load_defaults

DEFAULTS: dict[str, Any] = load_defaults("eval/speed_features")
"""The suite's defaults, from ``configs/eval/speed_features.yaml``."""


def speech_like(duration_s: float, sr: int, seed: int = 0) -> np.ndarray:
    """(N,) float32 procedural speech-like audio: phrases of voiced syllables (~5/s) with
    falling pitch contours and stressed syllables, noise bursts for consonants, pauses."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * sr))
    out = np.zeros(n)
    t = 0.0
    while t < duration_s:
        phrase_end = min(duration_s, t + rng.uniform(1.0, 3.5))
        f0 = rng.uniform(100, 220)
        while t < phrase_end:
            dur = rng.uniform(0.12, 0.26)
            a, b = int(t * sr), min(n, int((t + dur) * sr))
            if b <= a:
                break
            m = b - a
            tt = np.arange(m) / sr
            stress = 1.0 if rng.random() < 0.3 else 0.45
            pitch = f0 * (1.0 + 0.15 * stress) * (1.0 - 0.25 * tt / dur)
            phase = 2 * np.pi * np.cumsum(pitch) / sr
            voiced = sum(np.sin(k * phase) / k for k in range(1, 8))
            env = np.sin(np.pi * np.arange(m) / m) ** 2
            if rng.random() < 0.5:  # a consonant: a short noise burst at the onset
                c = min(m, int(0.04 * sr))
                env[:c] *= 0.3
                out[a : a + c] += 0.15 * stress * rng.standard_normal(c)
            out[a:b] += 0.3 * stress * env * voiced
            t += dur + rng.uniform(0.0, 0.05)
        t = phrase_end + rng.uniform(0.2, 0.8)  # pause between phrases
    out += 1e-4 * rng.standard_normal(n)  # room noise: no digital silence
    return out.astype(np.float32)


def librosa_plain(wave: np.ndarray, sr: int) -> np.ndarray:
    """The straightforward pipeline a user would write: each librosa feature from the
    signal itself (its own STFT and mel), librosa defaults except the fixed tuning (0.0, as
    in our features; estimating it would make the baseline several times slower).
    (T', 181) frames."""
    import librosa

    y = resample(wave, sr)
    mfcc = librosa.feature.mfcc(y=y, sr=SR, n_mfcc=N_MFCC, hop_length=HOP)
    delta = librosa.feature.delta(mfcc, mode="interp" if mfcc.shape[1] >= 9 else "nearest")
    chroma = librosa.feature.chroma_stft(y=y, sr=SR, hop_length=HOP, tuning=0.0)
    onset = librosa.onset.onset_strength(y=y, sr=SR, hop_length=HOP)
    tg = librosa.feature.tempogram(onset_envelope=onset, sr=SR, hop_length=HOP, win_length=TEMPO_WIN)
    return np.concatenate([mfcc, delta, chroma, onset[None], tg]).T


def _stream(wave: np.ndarray, sr: int, chunk: int, tempogram: str, jit: bool | None = None) -> int:
    ex = StreamingFeatureExtractor(sr, tempogram=tempogram, jit=jit)
    n = 0
    for i in range(0, len(wave), chunk):
        n += len(ex.push(wave[i : i + chunk]))
    return n + len(ex.flush())


def _push_latencies(wave: np.ndarray, sr: int, chunk: int, tempogram: str) -> np.ndarray:
    """CPU seconds of each push() call in one streaming pass."""

    ex = StreamingFeatureExtractor(sr, tempogram=tempogram)
    out = []
    for i in range(0, len(wave), chunk):
        t0 = time.process_time()
        ex.push(wave[i : i + chunk])
        out.append(time.process_time() - t0)
    return np.asarray(out)


def _baseline(wave: np.ndarray, sr: int, window_s: float, every_s: float) -> int:
    win, step = int(window_s * sr), int(every_s * sr)
    n = 0
    for end in range(step, len(wave) + 1, step):
        n += len(librosa_plain(wave[max(0, end - win) : end], sr))
    return n


def _official(wave: np.ndarray, sr: int, window_s: float) -> int:
    """The release's server path (features=official): every ``window_s`` window resampled and
    pushed into :class:`~proact.audio.official.OfficialStreamingFeatures`. Frames emitted."""
    from proact.audio.official import OfficialStreamingFeatures

    ex, step, n = OfficialStreamingFeatures(), int(window_s * sr), 0
    for a in range(0, len(wave), step):
        new, _ = ex.push_window(wave[a : a + step], sr)
        n += 0 if new is None else len(new)
    return n


def _official_rows(cfg: dict[str, Any], add: Any) -> dict[str, Any]:
    """Rows and verdict of the official features (issue 28) at each rate."""
    dur, win = float(cfg["official_duration_s"]), float(cfg["official_window_s"])
    rows = [
        add(
            "official",
            sr,
            lambda w=speech_like(dur, sr, seed=int(cfg["seed"])), s=sr: _official(w, s, win),
            dur,
            f"the release's 181-d features: {win:g} s windows, 3 s buffer recomputed (HPSS, chroma_cqt)",
        )
        for sr in [int(r) for r in cfg["rates"]]
    ]
    worst = min(r["x_realtime_cpu"] for r in rows)
    return {
        "official_x_realtime_cpu_min": worst,
        "official_x_realtime_wall_min": min(r["x_realtime_wall"] for r in rows),
        "target_official_x": float(cfg["target_official_x"]),
        "meets_official_target_cpu": worst >= float(cfg["target_official_x"]),
    }


def _rate_rows(cfg: dict[str, Any], sr: int, add: Any, jit: bool, mode: str, dur: float) -> dict[str, Any]:
    """Offline, streaming (and its numpy path) and baseline rows at input rate ``sr`` through
    ``add``; -> the rate's streaming-over-baseline ratios and push latencies."""
    wave = speech_like(dur, sr, seed=int(cfg["seed"]))
    chunk = max(1, int(round(float(cfg["chunk_s"]) * sr)))
    off = add(
        "offline", sr, lambda w=wave, s=sr: extract_features(w, s, tempogram=mode), dur, "whole file, librosa"
    )
    st = add(
        "streaming",
        sr,
        lambda w=wave, s=sr, c=chunk: _stream(w, s, c, mode),
        dur,
        f"push() of {chunk} samples ({chunk / sr * 1000:.1f} ms)"
        + ("" if jit else ", numba missing: numpy path"),
    )
    if cfg["numpy_path"] and jit:
        add(
            "streaming_numpy",
            sr,
            lambda w=wave, s=sr, c=chunk: _stream(w, s, c, mode, False),
            dur,
            "same, numpy fallback without numba kernels",
        )
    base = add(
        "baseline",
        sr,
        lambda w=wave, s=sr: _baseline(w, s, cfg["baseline_window_s"], cfg["baseline_every_s"]),
        dur,
        f"plain librosa, {cfg['baseline_window_s']:g} s window every {cfg['baseline_every_s']:g} s",
    )
    lat = _push_latencies(wave, sr, chunk, mode)
    return {
        "streaming_over_baseline_cpu": st["x_realtime_cpu"] / base["x_realtime_cpu"],
        "streaming_over_baseline_wall": st["x_realtime_wall"] / base["x_realtime_wall"],
        "offline_x_cpu": off["x_realtime_cpu"],
        "push_cpu_ms_p50": float(np.median(lat) * 1e3),
        "push_cpu_ms_p99": float(np.quantile(lat, 0.99) * 1e3),
        "latency_frames": StreamingFeatureExtractor(sr, tempogram=mode).latency_frames,
    }


def run(cfg: dict[str, Any], timer: Any) -> dict[str, Any]:
    dur = float(cfg["duration_s"])
    reps, warm = int(cfg["repeats"]), int(cfg["warmup"])
    mode = str(cfg["tempogram"])
    rows: list[dict[str, Any]] = []
    extract_features(speech_like(1.0, 16000), 16000)  # numba JIT of librosa, outside timing
    jit = StreamingFeatureExtractor(16000)._jit is not None

    def add(name: str, sr: int, fn: Any, audio_s: float, note: str = "") -> dict[str, Any]:
        m = timer.median_time(fn, repeats=reps, warmup=warm, label=f"{name} @ {sr} Hz")
        row = {
            "mode": name,
            "input_hz": sr,
            "audio_s": round(audio_s, 3),
            "median_wall_s": m["median_s"],
            "median_cpu_s": m["median_cpu_s"],
            "x_realtime_wall": audio_s / m["median_s"] if m["median_s"] > 0 else float("inf"),
            "x_realtime_cpu": audio_s / m["median_cpu_s"] if m["median_cpu_s"] > 0 else float("inf"),
            "samples_wall_s": m["samples_s"],
            "samples_cpu_s": m["samples_cpu_s"],
            "note": note,
        }
        rows.append(row)
        return row

    per_rate: dict[int, dict[str, Any]] = {}
    for sr in [int(r) for r in cfg["rates"]]:
        per_rate[sr] = _rate_rows(cfg, sr, add, jit, mode, dur)
    official = _official_rows(cfg, add) if cfg["official"] else {}
    worst = min(r["x_realtime_cpu"] for r in rows if r["mode"] == "streaming")
    worst_wall = min(r["x_realtime_wall"] for r in rows if r["mode"] == "streaming")
    target = float(cfg["target_streaming_x"])
    return {
        "rows": rows,
        "columns": [
            "mode",
            "input_hz",
            "audio_s",
            "median_wall_s",
            "x_realtime_wall",
            "median_cpu_s",
            "x_realtime_cpu",
            "note",
        ],
        "per_rate": {str(k): v for k, v in per_rate.items()},
        "notes": [
            "x_realtime = seconds of audio per second of compute, per stream, one thread. The CPU "
            "figure divides by process CPU time; the wall figure also counts time other processes "
            "held the core, so on a shared machine (see the load average below) it is lower.",
            f"latency_frames: frames a streamed feature frame trails the audio (tempogram={mode}).",
        ],
        "summary": {
            "streaming_x_realtime_cpu_min": worst,
            "streaming_x_realtime_wall_min": worst_wall,
            "target_streaming_x": target,
            "meets_target_cpu": worst >= target,
            "meets_target_wall": worst_wall >= target,
            "tempogram": mode,
            "numba_kernels": jit,
            **official,
        },
    }
