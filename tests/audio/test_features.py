"""Audio features: shape at any rate, meaning of each block, streaming == offline, WAV errors."""

from __future__ import annotations

import struct

import numpy as np
import pytest

pytest.importorskip("librosa")

from proact.audio.layout import DELTA_HALF, FEATURE_DIM, FEATURE_SLICES, FPS, HOP, N_FFT, TEMPOGRAM_MODES  # noqa: E402
from proact.audio.offline import extract_features  # noqa: E402
from proact.audio.streaming import StreamingFeatureExtractor  # noqa: E402
from proact.audio.wav import load_wav, write_wav  # noqa: E402
from proact.core.constants import DEFAULT_TEMPOGRAM  # noqa: E402
from proact.errors import AudioError  # noqa: E402
from proact.eval.speed_features import speech_like  # noqa: E402

RATES = [16000, 22050, 44100, 48000, 15360]


@pytest.fixture(scope="session", autouse=True)
def warm_librosa():
    """librosa's numba JIT (seconds) is paid once for the whole session."""
    extract_features(np.zeros(16000, np.float32) + 1e-3, 16000)


def _noise(sr: int, seconds: float, seed: int = 0) -> np.ndarray:
    return (0.1 * np.random.default_rng(seed).standard_normal(int(sr * seconds))).astype(np.float32)


def _stream(
    x: np.ndarray,
    sr: int,
    seed: int,
    mode: str = DEFAULT_TEMPOGRAM,
    max_chunk: int = 4000,
    jit: bool | None = None,
):
    """Push x in random chunk sizes (1 sample up to max_chunk); returns frames and the
    worst shortfall of emitted frames versus audio pushed, measured after every push."""
    rng = np.random.default_rng(seed)
    ex = StreamingFeatureExtractor(sr, tempogram=mode, jit=jit)
    outs, i, worst = [], 0, 0
    while i < len(x):
        k = int(rng.integers(1, max_chunk))
        outs.append(ex.push(x[i : i + k]))
        i = min(len(x), i + k)
        worst = max(worst, i * FPS // sr - sum(len(o) for o in outs))
    outs.append(ex.flush())
    return np.concatenate(outs), worst, ex


@pytest.mark.parametrize("sr", RATES)
def test_shape_and_finite_at_every_rate(sr):
    n = int(sr * 2.37) + 11  # not a whole number of frames
    f = extract_features(np.resize(_noise(sr, 3), n), sr)
    assert f.shape == (round(n * 30 / sr), FEATURE_DIM) == (71, 181)
    assert f.dtype == np.float32 and np.isfinite(f).all()
    assert sum(s.stop - s.start for s in FEATURE_SLICES.values()) == FEATURE_DIM


def test_unknown_tempogram_mode_is_a_config_error():
    from proact.errors import ConfigError

    with pytest.raises(ConfigError, match="tempogram='full'"):
        StreamingFeatureExtractor(16000, tempogram="full")
    with pytest.raises(ConfigError):
        extract_features(np.zeros(100), 16000, tempogram="full")


def test_empty_and_bad_wave():
    assert extract_features(np.zeros(0), 48000).shape == (0, 181)
    with pytest.raises(AudioError, match="NaN or Inf"):
        extract_features(np.array([0.0, np.nan, 0.0]), 16000)
    with pytest.raises(AudioError, match="mono wave"):
        extract_features(np.zeros((2, 100)), 16000)
    with pytest.raises(AudioError, match="sample rate"):
        extract_features(np.zeros(100), 0)


def test_blocks_mean_what_they_say():
    sr = 48000
    t = np.arange(sr * 6) / sr
    # A4 tone (pitch class A = index 9 with C at 0) with a click every 0.5 s (15 frames)
    x = 0.3 * np.sin(2 * np.pi * 440.0 * t)
    clicks = np.arange(int(0.25 * sr), len(t), sr // 2)
    for c in clicks:
        x[c : c + 96] += 0.8 * np.hanning(96)
    f = extract_features(x, sr)
    chroma = f[:, FEATURE_SLICES["chroma"]]
    assert np.bincount(chroma[10:-10].argmax(axis=1)).argmax() == 9
    onset = f[:, 52]
    peaks = np.flatnonzero(onset > onset.mean() + 2 * onset.std())
    click_frames = np.round(clicks / sr * 30).astype(int)
    assert all(np.min(np.abs(click_frames - p)) <= 3 for p in peaks)
    assert len(set(np.round(peaks / 15))) >= 10  # nearly every click is seen
    tg = f[60:-60, FEATURE_SLICES["tempogram"]].mean(axis=0)
    assert tg[0] == pytest.approx(1.0, abs=1e-5)  # max-normalised at lag 0
    assert 14 <= int(np.argmax(tg[5:40])) + 5 <= 16  # the 15-frame period
    mfcc = f[:, :20]
    delta = f[:, 20:40]
    # delta is the local slope of the MFCCs: (-4..4)/60 regression over 9 frames
    t0 = 30
    slope = np.arange(-4, 5) @ mfcc[t0 - 4 : t0 + 5] / 60
    np.testing.assert_allclose(delta[t0], slope, atol=1e-3)


@pytest.mark.parametrize("sr", RATES)
@pytest.mark.parametrize("mode", TEMPOGRAM_MODES)
def test_streaming_equals_offline(sr, mode):
    x = speech_like(4.3, sr, seed=sr) + 0.01 * _noise(sr, 4.3)[: int(round(4.3 * sr))]
    off = extract_features(x, sr, tempogram=mode)
    st, worst, ex = _stream(x, sr, seed=sr + len(mode), mode=mode)
    assert st.shape == off.shape
    assert ex.warmup_frames == 0
    np.testing.assert_array_less(np.abs(st - off).max(), 1e-4)  # from the first frame on
    startup = 0 if mode == "centered" else DELTA_HALF  # frames 0-3 wait for frame 8 once
    assert worst <= ex.latency_frames + startup
    assert worst >= ex.latency_frames - 1  # the documented latency is not padded


@pytest.mark.parametrize("mode", TEMPOGRAM_MODES)
@pytest.mark.parametrize("sr", [48000, 22050])
def test_numpy_path_equals_offline_too(sr, mode):
    """The numpy fallback (no numba) gives the same frames as the compiled kernels."""
    x = speech_like(3.0, sr, seed=7)
    off = extract_features(x, sr, tempogram=mode)
    st_np, _, ex = _stream(x, sr, seed=1, mode=mode, jit=False)
    assert ex._jit is None
    st_jit, _, ex = _stream(x, sr, seed=1, mode=mode, jit=True)
    assert ex._jit is not None
    assert np.abs(st_np - off).max() <= 1e-4 and np.abs(st_jit - st_np).max() <= 1e-9


@pytest.mark.parametrize(
    ("sr", "seconds", "max_chunk"), [(16000, 1.2, 40), (44100, 3.1, 30000), (8000, 2.0, 900)]
)
def test_streaming_random_signal_tiny_and_large_chunks(sr, seconds, max_chunk):
    x = _noise(sr, seconds, seed=3)
    off = extract_features(x, sr)
    st, _, _ = _stream(x, sr, seed=max_chunk, max_chunk=max_chunk)
    assert np.abs(st - off).max() <= 1e-4


@pytest.mark.parametrize("sr", [15360, 44100, 48000])  # identity, upfirdn and block resamplers
def test_streaming_survives_a_reused_chunk_buffer(sr):
    """Audio callbacks refill one array: the extractor must not keep views of it."""
    x = speech_like(2.5, sr, seed=9).astype(np.float64)
    off = extract_features(x, sr)
    ex = StreamingFeatureExtractor(sr)
    chunk = np.empty(sr // 30)
    outs = []
    for i in range(0, len(x), len(chunk)):
        part = x[i : i + len(chunk)]
        chunk[: len(part)] = part
        outs.append(ex.push(chunk[: len(part)]))
        chunk[:] = 123.0  # scribble over it before the next push
    outs.append(ex.flush())
    assert np.abs(np.concatenate(outs) - off).max() <= 1e-4


@pytest.mark.parametrize("seconds", [0.0, 0.01, 0.1, 0.25, 0.31])
def test_streaming_short_inputs(seconds):
    """Fewer than 9 frames: the delta edge rule and the end padding still agree."""
    sr = 16000
    x = _noise(sr, seconds, seed=1)
    off = extract_features(x, sr)
    st, _, _ = _stream(x, sr, seed=2, max_chunk=500)
    assert st.shape == off.shape
    if len(off):
        assert np.abs(st - off).max() <= 1e-4


def test_streaming_buffers_stay_bounded_and_reset_repeats():
    sr = 48000
    x = speech_like(20.0, sr, seed=5)
    ex = StreamingFeatureExtractor(sr)
    chunk = sr // 30
    first = np.concatenate([ex.push(x[i : i + chunk]) for i in range(0, len(x), chunk)] + [ex.flush()])
    # O(window) state after 600 frames: nothing grows with the stream's length
    assert len(ex._F.a) <= 1024 and len(ex._on.a) <= 1024
    assert len(ex._y) < N_FFT + HOP and len(ex._rs.buf) < 2 * chunk
    with pytest.raises(RuntimeError, match="reset"):
        ex.push(x[:10])
    ex.reset()
    again = np.concatenate([ex.push(x[i : i + chunk]) for i in range(0, len(x), chunk)] + [ex.flush()])
    np.testing.assert_array_equal(first, again)
    with pytest.raises(AudioError, match="NaN"):
        ex.reset() or ex.push(np.array([0.0, np.inf]))
    with pytest.raises(AudioError, match="one stream"):
        ex.push(np.zeros((2, 100)))
    assert len(ex.push(np.zeros((1, 100)))) == 0  # a (1, n) row is one stream


# ----------------------------------------------------------------------------- WAV files
def test_wav_round_trip(tmp_path):
    sr = 22050
    stereo = np.stack([speech_like(0.5, sr, 1), speech_like(0.5, sr, 2)])
    path = write_wav(tmp_path / "a.wav", stereo, sr)
    wave, rate = load_wav(path, expect_channels=2, expect_sr=sr)
    assert rate == sr and wave.shape == stereo.shape and wave.dtype == np.float32
    np.testing.assert_allclose(wave, np.clip(stereo, -1, 1), atol=1.0 / 32767)


@pytest.mark.parametrize(
    ("fmt", "subtype"),
    [
        ("WAV", "PCM_16"),
        ("WAV", "FLOAT"),
        ("WAVEX", "PCM_24"),
        ("WAV", "PCM_U8"),
        ("WAV", "PCM_32"),
        ("WAV", "DOUBLE"),
    ],
)
def test_wav_matches_libsndfile(tmp_path, fmt, subtype):
    sf = pytest.importorskip("soundfile")
    data = np.stack([speech_like(0.2, 16000, 3), -speech_like(0.2, 16000, 4)], axis=1)
    path = tmp_path / f"{fmt}_{subtype}.wav"
    sf.write(path, data, 16000, format=fmt, subtype=subtype)
    ref, sr = sf.read(path, dtype="float32", always_2d=True)
    wave, rate = load_wav(path, expect_channels=2)
    assert rate == sr == 16000
    np.testing.assert_allclose(wave, ref.T, atol=1e-6)


def _float_wav(path, data: np.ndarray, sr: int, ch: int = 1) -> None:
    body = data.astype("<f4").tobytes()
    fmt = struct.pack("<HHIIHH", 3, ch, sr, sr * ch * 4, ch * 4, 32)
    path.write_bytes(
        b"RIFF"
        + struct.pack("<I", 4 + 24 + 8 + len(body))
        + b"WAVE"
        + b"fmt "
        + struct.pack("<I", 16)
        + fmt
        + b"data"
        + struct.pack("<I", len(body))
        + body
    )


def test_wav_float_and_24bit(tmp_path):
    _float_wav(tmp_path / "f.wav", np.array([0.5, -0.25, 1.0]), 8000)
    wave, sr = load_wav(tmp_path / "f.wav")
    assert sr == 8000 and np.allclose(wave, [[0.5, -0.25, 1.0]])
    vals = np.array([-(1 << 23), -1, 0, 1 << 22], dtype=np.int64)
    b = b"".join(int(v & 0xFFFFFF).to_bytes(3, "little") for v in vals)
    fmt = struct.pack("<HHIIHH", 1, 1, 16000, 48000, 3, 24)
    (tmp_path / "i24.wav").write_bytes(
        b"RIFF"
        + struct.pack("<I", 36 + len(b))
        + b"WAVE"
        + b"fmt "
        + struct.pack("<I", 16)
        + fmt
        + b"data"
        + struct.pack("<I", len(b))
        + b
    )
    wave, _ = load_wav(tmp_path / "i24.wav")
    np.testing.assert_allclose(wave[0], vals / float(1 << 23))


def test_wav_errors_name_the_file(tmp_path):
    good = write_wav(tmp_path / "good.wav", speech_like(0.3, 16000), 16000)
    raw = good.read_bytes()
    cases = {
        "truncated.wav": (raw[: len(raw) // 2], "truncated"),
        "odd.wav": (raw[:-1], "truncated"),
        "garbage.wav": (np.random.default_rng(0).bytes(500), "not a RIFF/WAVE"),
        "empty.wav": (b"", "not a RIFF/WAVE"),
        "nodata.wav": (raw[:36], "no 'data' chunk"),
    }
    for name, (content, msg) in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(AudioError, match=msg) as exc:
            load_wav(tmp_path / name)
        assert name in str(exc.value) and exc.value.path.endswith(name)
    with pytest.raises(AudioError, match="48000 Hz") as exc:
        load_wav(good, expect_sr=48000)
    assert "good.wav" in str(exc.value)
    with pytest.raises(AudioError, match="mono where 2 channels") as exc:
        load_wav(good, expect_channels=2)
    assert "good.wav" in str(exc.value)
    with pytest.raises(AudioError, match="file not found") as exc:
        load_wav(tmp_path / "missing.wav")
    assert "missing.wav" in str(exc.value)


def test_float_wav_with_nan_names_the_file_channel_and_sample(tmp_path):
    sf = pytest.importorskip("soundfile")
    data = np.zeros((1600, 2), dtype=np.float32)
    data[:, 0] = 0.25
    data[800, 1] = np.nan
    path = tmp_path / "nan_float.wav"
    sf.write(path, data, 16000, subtype="FLOAT")
    with pytest.raises(
        AudioError,
        match=r"nan_float\.wav: float samples contain NaN/Inf: channel 1, sample 800 "
        r"\(0\.050 s\) is nan; 1 non-finite",
    ) as exc:
        load_wav(path, expect_channels=2)
    assert exc.value.path == str(path)
    # the same refusal for a float64 file with an inf, written by hand
    _float_wav(tmp_path / "inf.wav", np.array([0.1, np.inf, 0.2]), 8000)
    with pytest.raises(AudioError, match=r"inf\.wav: .*channel 0, sample 1 .* is inf"):
        load_wav(tmp_path / "inf.wav")


@pytest.mark.parametrize("subtype", ["FLOAT", "DOUBLE"])
def test_float_wav_far_outside_unit_range_is_refused_headroom_is_kept(tmp_path, subtype):
    sf = pytest.importorskip("soundfile")
    pcm_units = (np.sin(np.linspace(0, 20, 4000)) * 32767.0).astype(np.float64)  # float file in PCM units
    path = tmp_path / f"pcm_units_{subtype}.wav"
    sf.write(path, pcm_units, 16000, subtype=subtype)
    with pytest.raises(
        AudioError,
        match=rf"pcm_units_{subtype}\.wav: float samples reach 3\.27\d*e\+04, far outside "
        r"\[-1, 1\].*first at channel 0, sample \d+",
    ):
        load_wav(path)
    # +6 dBFS of headroom is legal float audio: returned as stored, not clipped or rescaled
    hot = np.sin(np.linspace(0, 20, 4000)) * 2.0
    sf.write(tmp_path / "hot.wav", hot, 16000, subtype=subtype)
    wave, _ = load_wav(tmp_path / "hot.wav")
    np.testing.assert_allclose(wave[0], hot, atol=1e-6)
    assert wave.flags.writeable and wave.dtype == np.float32
    # a float64 value beyond float32's range is reported as a peak, not as an inf
    huge = hot.copy()
    huge[7] = 1e300
    sf.write(tmp_path / "huge.wav", huge, 16000, subtype="DOUBLE")
    with pytest.raises(AudioError, match=r"huge\.wav: float samples reach 1e\+300.*sample 7"):
        load_wav(tmp_path / "huge.wav")


# ----------------------------------------------------------------------------- feature record
def test_causal_is_the_default_and_its_lookahead_is_what_streaming_waits_for():
    from proact.audio.layout import SR, feature_config, lookahead_frames

    assert DEFAULT_TEMPOGRAM == "causal"
    assert StreamingFeatureExtractor(16000).tempogram == "causal"
    x = speech_like(2.0, SR, seed=3)
    np.testing.assert_array_equal(extract_features(x, SR), extract_features(x, SR, tempogram="causal"))
    assert np.abs(extract_features(x, SR) - extract_features(x, SR, tempogram="centered")).max() > 1e-2
    for mode in TEMPOGRAM_MODES:
        # at the feature rate no resampler stands between: the recorded look-ahead is the wait
        ex = StreamingFeatureExtractor(SR, tempogram=mode)
        assert ex.latency_frames == lookahead_frames(mode) == ex.features["lookahead_frames"]
        assert feature_config(mode) == {
            "tempogram": mode,
            "lookahead_frames": lookahead_frames(mode),
            "fps": FPS,
            "dim": FEATURE_DIM,
        }
    assert lookahead_frames("causal") == 5 and lookahead_frames("centered") == 62


def test_a_feature_mismatch_names_both_and_legacy_records_only_warn(caplog):
    from proact.audio.layout import feature_config
    from proact.core.export import check_features
    from proact.errors import CheckpointError

    causal, centred = feature_config("causal"), feature_config("centered")
    assert check_features(causal, causal, "m.pt") is True
    with pytest.raises(CheckpointError, match=r"m\.pt: .*tempogram='centered'.*tempogram='causal'"):
        check_features(centred, causal, "m.pt")
    with pytest.raises(CheckpointError, match="lookahead_frames"):
        check_features({**causal, "lookahead_frames": 9}, causal)
    with pytest.raises(CheckpointError, match="no 'tempogram'"):
        check_features({"fps": 30}, causal)
    with caplog.at_level("WARNING"):
        assert check_features(None, causal, "old.pt") is False
    assert "old.pt" in caplog.text and "records no feature configuration" in caplog.text
