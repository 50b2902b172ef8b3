"""Speed suite ``generator``: T_gen per 1 s motion chunk, flow matching vs DDIM, with/without ControlNet.

``python -m proact.eval speed suite=generator preset=small steps=50 dtype=fp32 device=cpu``

Every row times the library's own path: one :meth:`StreamingGenerator.step` (audio in,
normalisation, noise, the chunk's conditioning and solver steps, the clamped overlap, motion
out) on a stream in its steady state. One chunk = one window of ``window`` frames whose first
``overlap`` frames are the cached previous frames, i.e. ``window - overlap`` new frames (30 =
1 s at 30 fps). Variants on the same backbone in the same process: flow matching audio-only,
with the intention ControlNet (its text context computed once per intention, as in
streaming), the ControlNet with classifier-free guidance (``guidance`` != 1), the audio-only
path with guidance on the audio (``audio_guidance`` != 1, the default backbone recipe's
sampling, held to the audio-only target), and DDIM with
``ddim_steps`` steps. Weights are random (timing does not depend on them; the
zero-initialised layers get small random values so no kernel sees all-zero weights) and the
intention's text features are random tokens (``text_encoder=minilm`` also times encoding one
string). The variants alternate over ``rounds`` rounds (drift on a shared machine hits them
alike); every turn after the first starts with ``switch_warmup`` untimed calls, so each
variant is timed warm, as a stream runs it. Reported: median wall-clock per chunk, process-CPU
time on the CPU, the CUDA-event span of the step on a GPU, T_gen / T_motion, the flow-vs-DDIM
speedup, the ControlNet overhead and each row's per-round medians.

GPU (``device=cuda``): ``cuda_graphs=true`` (default) runs the generator with ``graphs=True``:
each chunk variant is replayed as a CUDA graph over static buffers, checked against eager when
the graph is built (the check's largest difference is in the summary); DDIM chunks run eagerly.
``compile=true`` instead compiles the per-step networks (``torch.compile``,
``mode="reduce-overhead"`` on CUDA) by :func:`proact.motion.compiled.compile_step_networks`.
``eager_reference=true`` adds the plain eager rows.
Targets: on the CPU T_gen / T_motion <= ``target_rtf_audio`` / ``target_rtf_controlnet``; on
CUDA <= ``target_ms_audio_gpu`` / ``target_ms_controlnet_gpu`` ms per chunk (an H100, the paper
preset = the authors' released size, 6 x 512, 46.7 M parameters, 50 steps, batch 1) and a ControlNet overhead <= ``target_cn_overhead_gpu``; FM vs DDIM
>= ``target_fm_vs_ddim`` on both. ``paper_row`` (default: on CUDA) adds the like-for-like row
for the paper's 425 / 648 ms on an RTX 4090: the ``paper_preset`` network, a
``paper_window``-frame window with ``paper_overlap`` cached frames and full prefix attention.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from proact.cli import load_defaults
from proact.core.constants import (
    FEATURES_PER_STREAM,
    FPS,
)
from proact.errors import ConfigError
from proact.eval.speed import run_suite

DEFAULTS: dict[str, Any] = load_defaults("eval/speed_generator")

STREAM, PAPER_LIKE = "stream", "paper-like"


def _build(cfg: dict[str, Any], dtype, device, preset: str, window: int, extra: dict[str, Any] | None = None):
    import torch

    from proact.motion.controlnet import ControlNetDiT
    from proact.motion.dit import DiT, preset_config

    torch.manual_seed(int(cfg["seed"]))
    arch = {"max_len": max(300, int(window)), **dict(cfg.get("arch") or {}), **dict(extra or {})}
    base = DiT(preset_config(preset, int(cfg["motion_dim"]), **arch))
    cn = ControlNetDiT(base, int(cfg["text_dim"]))
    with torch.no_grad():  # zero-initialised layers get small values: timing with live weights
        for p in cn.parameters():
            if p.dim() > 0 and p.abs().sum() == 0:
                p.normal_(0.0, 0.02)
    return base.to(device=device, dtype=dtype).eval(), cn.to(device=device, dtype=dtype).eval()


class RandomTokens:
    """Text features for timing: ``tokens`` random vectors of size ``dim`` per string (seeded
    by the string), all unmasked. The ControlNet's cost does not depend on what they say."""

    def __init__(self, dim: int, tokens: int, seed: int = 0) -> None:
        self.dim, self.tokens, self.seed = int(dim), int(tokens), int(seed)

    def encode(self, texts: list[str]):
        import torch

        feats = [
            torch.randn(self.tokens, self.dim, generator=torch.Generator().manual_seed(self.seed + len(t)))
            for t in texts
        ]
        return torch.stack(feats), torch.ones(len(texts), self.tokens, dtype=torch.bool)


class _StreamChunk:
    """One :meth:`StreamingGenerator.step` on fixed audio: the chunk a stream runs, by the
    generator's own path (graph replay or eager)."""

    def __init__(
        self,
        cfg: dict[str, Any],
        model,
        dtype,
        device,
        variant: str,
        solver: str,
        graphs: bool,
        window: int,
        overlap: int,
    ) -> None:
        from proact.motion.streaming import StreamingGenerator

        self.steps = int(cfg["steps"] if solver == "euler" else cfg["ddim_steps"])
        kw: dict[str, Any] = dict(
            window=window,
            overlap=overlap,
            steps=self.steps,
            sampler="flow" if solver == "euler" else "ddim",
            dtype=dtype,
            device=device,
            seed=int(cfg["seed"]),
            graphs=graphs,
            seam_blend=int(cfg["seam_blend"]),
        )
        if variant.startswith("controlnet"):
            kw.update(
                text_encoder=RandomTokens(int(cfg["text_dim"]), int(cfg["text_tokens"]), int(cfg["seed"])),
                guidance=float(cfg["guidance"]) if variant == "controlnet-guided" else 1.0,
                guidance_until=float(cfg["guidance_until"]),
            )
        if variant == "audio-guided":
            kw.update(
                audio_guidance=float(cfg["audio_guidance"]),
                audio_guidance_until=float(cfg["audio_guidance_until"]),
            )
        self.gen = StreamingGenerator(model, **kw)
        if variant.startswith("controlnet"):
            self.gen.set_intention("The person waves the right hand.")  # encoded once, as in streaming
        rng = np.random.default_rng(int(cfg["seed"]) + 1)
        new = window - overlap
        self.a = rng.normal(size=(new, FEATURES_PER_STREAM)).astype(np.float32)
        self.u = rng.normal(size=(new, FEATURES_PER_STREAM)).astype(np.float32)

    def __call__(self) -> None:
        self.gen.step(self.a, self.u)

    def graph_check(self) -> tuple[int, float | None]:
        """(graphs built, largest graph-vs-eager difference at build time)."""
        r = self.gen._runner
        if r is None or not r.builds:
            return 0, None
        errs = [v.max_err for v in r.variants.values() if v.max_err is not None]
        return r.builds, max(errs) if errs else None


@dataclass
class _Entry:
    setting: str
    preset: str
    variant: str
    solver: str
    mode: str
    window: int
    overlap: int
    chunk: _StreamChunk


def _timed(timer, fn, cfg, device, label):
    import torch

    spans: list[tuple[Any, Any]] = []

    def call():
        if device.type == "cuda":
            e0, e1 = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
            e0.record()
            fn()
            e1.record()
            torch.cuda.synchronize()
            spans.append((e0, e1))
        else:
            fn()

    rec = timer.median_time(call, repeats=int(cfg["repeats"]), warmup=int(cfg["warmup"]), label=label)
    if spans:  # the timed calls are the last `repeats`; their CUDA-event spans
        rec["samples_gpu_s"] = [a.elapsed_time(b) / 1e3 for a, b in spans[-len(rec["samples_s"]) :]]
    return rec


def _paper_row(cfg: dict[str, Any], device) -> bool:
    v = cfg["paper_row"]
    if v == "auto":
        return device.type == "cuda"
    if not isinstance(v, bool):
        raise ConfigError(f"speed generator: paper_row must be auto, true or false, got {v!r}")
    return v


def _check(cfg: dict[str, Any], device) -> None:
    import torch

    from proact.motion.streaming import resolve_dtype

    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError("speed generator: device=cuda but no CUDA device is available")
    for d in cfg["dtype"] if isinstance(cfg["dtype"], list) else [cfg["dtype"]]:
        resolve_dtype(d)  # unknown names fail here, before any timing
    if int(cfg["overlap"]) >= int(cfg["window"]):
        raise ConfigError("speed generator: overlap must be smaller than window")
    if int(cfg["paper_overlap"]) >= int(cfg["paper_window"]):
        raise ConfigError("speed generator: paper_overlap must be smaller than paper_window")
    if int(cfg["batch"]) != 1:
        raise ConfigError(
            f"speed generator: the suite times StreamingGenerator, which streams batch 1, got batch={cfg['batch']}"
        )


def verdicts(s: dict[str, Any], cfg: dict[str, Any], cuda: bool) -> dict[str, bool]:
    """The ``meets_*`` flags of one dtype's summary ``s`` (ms_audio, ms_controlnet, rtf_audio,
    rtf_controlnet, controlnet_overhead, fm_vs_ddim_speedup): on CUDA against the GPU targets
    (ms per chunk on the card, ControlNet overhead), on the CPU against the real-time factors."""
    if cuda:
        out = {
            "meets_ms_audio_gpu": s["ms_audio"] <= float(cfg["target_ms_audio_gpu"]),
            "meets_ms_controlnet_gpu": s["ms_controlnet"] <= float(cfg["target_ms_controlnet_gpu"]),
            "meets_cn_overhead_gpu": s["controlnet_overhead"] <= float(cfg["target_cn_overhead_gpu"]),
        }
    else:
        out = {
            "meets_rtf_audio": s["rtf_audio"] <= float(cfg["target_rtf_audio"]),
            "meets_rtf_controlnet": s["rtf_controlnet"] <= float(cfg["target_rtf_controlnet"]),
        }
        if "rtf_audio_guided" in s:  # the default recipe's audio path: the same target
            out["meets_rtf_audio_guided"] = s["rtf_audio_guided"] <= float(cfg["target_rtf_audio"])
    out["meets_fm_vs_ddim"] = s["fm_vs_ddim_speedup"] >= float(cfg["target_fm_vs_ddim"])
    return out


_Key = tuple[str, str, str]  # (setting, variant, solver)


def _summary_head(cfg: dict[str, Any], device, threads: int, t_motion: float) -> dict[str, Any]:
    """The summary's fields before the per-dtype figures: the setting, and the targets that
    the verdicts read (the GPU's on CUDA, the real-time factors on the CPU)."""
    import torch

    summary: dict[str, Any] = {
        "T_motion_s": t_motion,
        "torch_threads": threads,
        "device": str(device),
        "preset": str(cfg["preset"]),
        "weights": "random init (timing only)",
        "timed": "StreamingGenerator.step, steady state",
    }
    if device.type == "cuda":
        summary["gpu"] = torch.cuda.get_device_name(device)
        summary["torch"], summary["cuda_runtime"] = torch.__version__, torch.version.cuda
        summary["target_ms_audio_gpu"] = float(cfg["target_ms_audio_gpu"])
        summary["target_ms_controlnet_gpu"] = float(cfg["target_ms_controlnet_gpu"])
        summary["target_cn_overhead_gpu"] = float(cfg["target_cn_overhead_gpu"])
    else:
        summary["target_rtf_audio"] = float(cfg["target_rtf_audio"])
        summary["target_rtf_controlnet"] = float(cfg["target_rtf_controlnet"])
    summary["target_fm_vs_ddim"] = float(cfg["target_fm_vs_ddim"])
    return summary


def _networks(cfg: dict[str, Any], dtype, device, paper: bool) -> dict[str, tuple[Any, Any]]:
    """(backbone, ControlNet) per setting (the stream's; the paper-like one with ``paper``) in
    ``dtype``; with ``compile`` their per-step networks compiled."""
    from proact.motion.compiled import compile_step_networks

    nets = {STREAM: _build(cfg, dtype, device, str(cfg["preset"]), int(cfg["window"]))}
    if paper:
        nets[PAPER_LIKE] = _build(
            cfg,
            dtype,
            device,
            str(cfg["paper_preset"]),
            int(cfg["paper_window"]),
            {"prefix_attention": "full"},
        )
    if cfg["compile"]:
        mode = "reduce-overhead" if device.type == "cuda" else None
        # the per-step networks of the prepared samplers (prefix cached: only new frames run), by
        # the library's one rule; the ControlNet's base is the backbone, so the ControlNet's call
        # compiles the backbone's methods too and the backbone's call finds them done
        for base, cn in nets.values():
            for model in (cn, base):
                compile_step_networks(model, mode=mode)
    return nets


def _entries(
    cfg: dict[str, Any], nets: dict[str, tuple[Any, Any]], dtype, device, use_graphs: bool, main_mode: str
) -> list[_Entry]:
    """The timed chunks of one dtype, in row order: per setting its (variant, solver) pairs, a
    graph-replayed variant's eager reference (``eager_reference``) before its main mode."""
    stream = [("audio-only", "euler"), ("controlnet", "euler"), ("audio-only", "ddim")]
    if float(cfg["guidance"]) != 1.0:
        stream.append(("controlnet-guided", "euler"))
    if float(cfg["audio_guidance"]) != 1.0:
        stream.append(("audio-guided", "euler"))
    timed: list[_Entry] = []
    for setting, (base, cn) in nets.items():
        if setting == STREAM:
            win, ov, preset, vs = int(cfg["window"]), int(cfg["overlap"]), str(cfg["preset"]), stream
        else:
            win, ov, preset = int(cfg["paper_window"]), int(cfg["paper_overlap"]), str(cfg["paper_preset"])
            vs = [("audio-only", "euler"), ("controlnet", "euler")]
        for variant, solver in vs:
            model = cn if variant.startswith("controlnet") else base
            graphs = use_graphs and solver == "euler"  # DDIM chunks run eagerly
            modes = ([("eager", False)] if graphs and cfg["eager_reference"] else []) + [
                (main_mode if graphs or main_mode == "compiled" else "eager", graphs)
            ]
            for m, g in modes:
                chunk = _StreamChunk(cfg, model, dtype, device, variant, solver, g, win, ov)
                timed.append(_Entry(setting, preset, variant, solver, m, win, ov, chunk))
    return timed


@dataclass
class _Samples:
    """One entry's timed samples (s) over all rounds: wall clock, process CPU, CUDA-event span."""

    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    gpu: list[float] = field(default_factory=list)


def _time_rounds(
    cfg: dict[str, Any], timer, timed: list[_Entry], device, dname, rounds: int, per_round: int
) -> list[_Samples]:
    """Times the entries taking turns in ``rounds`` rounds of ``per_round`` repeats each, so a
    slow drift of the machine (other jobs, clocks) lands on every variant alike and the ratios
    stay fair -> each entry's samples, in ``timed`` order."""
    samples = [_Samples() for _ in timed]
    for r in range(rounds):
        for e, smp in zip(timed, samples, strict=True):
            # after another variant ran, its weights and buffers are out of the caches; a
            # streaming generator runs one variant chunk after chunk, so each turn starts
            # with `switch_warmup` untimed calls (without them the short FM chunk, not
            # DDIM's long loop, pays the refill: FM vs DDIM 3.6x vs 4.2x unalternated)
            warm = int(cfg["warmup"]) if r == 0 else int(cfg["switch_warmup"])
            rc = {**cfg, "repeats": per_round, "warmup": warm}
            name = e.variant if e.setting == STREAM else f"{PAPER_LIKE}/{e.variant}"
            label = f"{dname} {name} {e.solver}-{e.chunk.steps} {e.mode} (round {r + 1}/{rounds})"
            rec = _timed(timer, e.chunk, rc, device, label)
            smp.wall += rec["samples_s"]
            smp.cpu += rec["samples_cpu_s"]
            smp.gpu += rec.get("samples_gpu_s", [])
    return samples


def _rows(
    timed: list[_Entry], samples: list[_Samples], dname, per_round: int, cuda: bool
) -> tuple[list[dict[str, Any]], dict[_Key, float], dict[_Key, list[float]], list[tuple[int, float | None]]]:
    """One row per entry -> (rows, median wall s per (setting, variant, solver), the per-round
    medians of each, the graph checks of the CUDA-graph rows)."""
    rows: list[dict[str, Any]] = []
    med: dict[_Key, float] = {}
    per_round_med: dict[_Key, list[float]] = {}
    checks: list[tuple[int, float | None]] = []
    for e, smp in zip(timed, samples, strict=True):
        wall = smp.wall
        w = statistics.median(wall)
        k = (e.setting, e.variant, e.solver)
        med[k] = w  # a variant's eager reference comes first: its main mode wins
        per_round_med[k] = [
            statistics.median(wall[j : j + per_round]) for j in range(0, len(wall), per_round)
        ]
        new_s = (e.window - e.overlap) / FPS
        row = dict(
            setting=e.setting,
            preset=e.preset,
            dtype=str(dname),
            variant=e.variant,
            solver=e.solver,
            steps=e.chunk.steps,
            mode=e.mode,
            window=e.window,
            overlap=e.overlap,
            median_ms=1e3 * w,
        )
        if cuda:  # process CPU time on CUDA is the host spin-waiting in synchronize: left out
            row["median_gpu_ms"] = 1e3 * statistics.median(smp.gpu) if smp.gpu else None
        else:
            row["median_cpu_ms"] = 1e3 * statistics.median(smp.cpu)
        row.update(rtf=w / new_s, samples=len(wall), round_ms=[1e3 * x for x in per_round_med[k]])
        rows.append(row)
        if e.mode == "cuda-graph":
            checks.append(e.chunk.graph_check())
    return rows, med, per_round_med, checks


def _dtype_summary(
    cfg: dict[str, Any],
    med: dict[_Key, float],
    per_round_med: dict[_Key, list[float]],
    checks: list[tuple[int, float | None]],
    rounds: int,
    t_motion: float,
    cuda: bool,
    paper: bool,
) -> dict[str, Any]:
    """One dtype's summary figures (the run's summary prefixes them with the dtype's name):
    ms and T_gen / T_motion per chunk, FM vs DDIM, the ControlNet and guidance overheads, the
    verdicts, the graph checks and the paper-like row's ms."""
    fm, fmc = med[(STREAM, "audio-only", "euler")], med[(STREAM, "controlnet", "euler")]
    dd = med[(STREAM, "audio-only", "ddim")]
    s: dict[str, Any] = {
        "ms_audio": 1e3 * fm,
        "ms_controlnet": 1e3 * fmc,
        "rtf_audio": fm / t_motion,
        "rtf_controlnet": fmc / t_motion,
        "fm_vs_ddim_speedup": dd / fm,
        "controlnet_overhead": fmc / fm,
    }
    if rounds > 1:  # how far the host moves the ratio: one ratio of medians per round
        per = [
            d / f
            for f, d in zip(
                per_round_med[(STREAM, "audio-only", "euler")],
                per_round_med[(STREAM, "audio-only", "ddim")],
                strict=True,
            )
        ]
        s["fm_vs_ddim_round_min"], s["fm_vs_ddim_round_max"] = min(per), max(per)
    if (STREAM, "controlnet-guided", "euler") in med:
        s["rtf_controlnet_guided"] = med[(STREAM, "controlnet-guided", "euler")] / t_motion
        s["guidance_overhead_vs_controlnet"] = med[(STREAM, "controlnet-guided", "euler")] / fmc
    if (STREAM, "audio-guided", "euler") in med:
        s["ms_audio_guided"] = 1e3 * med[(STREAM, "audio-guided", "euler")]
        s["rtf_audio_guided"] = med[(STREAM, "audio-guided", "euler")] / t_motion
        s["audio_guidance_overhead"] = med[(STREAM, "audio-guided", "euler")] / fm
    s.update(verdicts(s, cfg, cuda))
    if checks:  # every graph was held against eager when built; the largest difference seen
        errs = [e for _, e in checks if e is not None]
        s["graphs_built"] = sum(n for n, _ in checks)
        s["graph_vs_eager_max_abs"] = max(errs) if errs else None
    if paper:
        s["paper_like_ms_audio"] = 1e3 * med[(PAPER_LIKE, "audio-only", "euler")]
        s["paper_like_ms_controlnet"] = 1e3 * med[(PAPER_LIKE, "controlnet", "euler")]
        s["paper_rtx4090_ms_audio"] = float(cfg["paper_ms_audio"])
        s["paper_rtx4090_ms_controlnet"] = float(cfg["paper_ms_controlnet"])
    return s


def _time_dtype(
    cfg: dict[str, Any], timer, dname, device, paper: bool, use_graphs: bool, main_mode: str, t_motion: float
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Builds, times and sums up one dtype -> (its rows, its summary figures). Its networks and
    chunks are freed on return, before the next dtype builds its own."""
    from proact.motion.streaming import resolve_dtype

    dtype = resolve_dtype(dname, device)
    nets = _networks(cfg, dtype, device, paper)
    timed = _entries(cfg, nets, dtype, device, use_graphs, main_mode)
    rounds = max(1, int(cfg["rounds"]))
    per_round = max(1, -(-int(cfg["repeats"]) // rounds))
    samples = _time_rounds(cfg, timer, timed, device, dname, rounds, per_round)
    rows, med, per_round_med, checks = _rows(timed, samples, dname, per_round, device.type == "cuda")
    del timed, nets
    return rows, _dtype_summary(
        cfg, med, per_round_med, checks, rounds, t_motion, device.type == "cuda", paper
    )


def _text_encode_s(cfg: dict[str, Any], timer, device) -> float:
    """Median seconds of ``text_encoder`` encoding one new intention string."""
    from proact.motion.text import build_text_encoder

    enc = build_text_encoder(str(cfg["text_encoder"]), device=str(device))
    texts = iter(f"The person waves the right hand, variant {i}." for i in range(10_000))
    rec = timer.median_time(
        lambda: enc.encode([next(texts)]),
        repeats=int(cfg["repeats"]),
        warmup=1,
        label=f"text encoder {cfg['text_encoder']} (once per intention)",
    )
    return rec["median_s"]


def _notes(cfg: dict[str, Any], paper: bool) -> list[str]:
    notes = [
        "T_gen per StreamingGenerator.step of window-overlap new frames (steady state); the ControlNet "
        "text context is computed once per intention outside the chunk; random-init weights."
    ]
    if paper:
        notes.append(
            f"paper-like rows: the {cfg['paper_preset']} preset, window {cfg['paper_window']}, "
            f"overlap {cfg['paper_overlap']}, full prefix attention, ms per window; the paper reports "
            f"{cfg['paper_ms_audio']:g} / {cfg['paper_ms_controlnet']:g} ms per chunk on an RTX 4090."
        )
    return notes


def run(cfg: dict[str, Any], timer) -> dict[str, Any]:
    import torch

    timer.limit_threads()
    threads = int(cfg["torch_threads"] or timer.threads)
    torch.set_num_threads(threads)
    device = torch.device(cfg["device"])
    _check(cfg, device)
    cuda = device.type == "cuda"
    dtypes = cfg["dtype"] if isinstance(cfg["dtype"], list) else [cfg["dtype"]]
    t_motion = (int(cfg["window"]) - int(cfg["overlap"])) / FPS
    use_graphs = cuda and bool(cfg["cuda_graphs"]) and not bool(cfg["compile"])
    main_mode = "cuda-graph" if use_graphs else ("compiled" if cfg["compile"] else "eager")
    paper = _paper_row(cfg, device)

    rows: list[dict[str, Any]] = []
    summary = _summary_head(cfg, device, threads, t_motion)
    for dname in dtypes:
        dtype_rows, s = _time_dtype(cfg, timer, dname, device, paper, use_graphs, main_mode, t_motion)
        rows += dtype_rows
        for key, v in s.items():
            summary[f"{dname}.{key}"] = v
        if cuda:
            torch.cuda.empty_cache()
    if cfg.get("text_encoder"):
        summary["text_encode_ms_per_intention"] = 1e3 * _text_encode_s(cfg, timer, device)

    columns = [
        "setting",
        "preset",
        "dtype",
        "variant",
        "solver",
        "steps",
        "mode",
        "median_ms",
        "median_gpu_ms" if cuda else "median_cpu_ms",
        "rtf",
    ]
    return {"rows": rows, "columns": columns, "summary": summary, "notes": _notes(cfg, paper)}


def _smoke() -> None:  # pragma: no cover - manual check: python -m proact.eval.speed_generator

    doc = run_suite(
        "generator",
        {
            "preset": "tiny",
            "steps": 4,
            "ddim_steps": 8,
            "repeats": 2,
            "warmup": 1,
            "out_dir": "outputs/speed/generator_smoke",
        },
    )
    print(doc["result"]["summary"])


if __name__ == "__main__":  # pragma: no cover
    t0 = time.perf_counter()
    _smoke()
    print(f"{time.perf_counter() - t0:.1f} s")
