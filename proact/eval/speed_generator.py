"""Speed suite ``generator``: T_gen per 1 s motion chunk, flow matching vs DDIM, with/without ControlNet.

``python -m proact.eval speed suite=generator preset=small steps=50 dtype=fp32 device=cpu``

One chunk = one streaming window of ``window`` frames whose first ``overlap`` frames are the
clamped cache, i.e. ``window - overlap`` new frames (30 = 1 s at 30 fps): the per-chunk audio
conditioning, ``steps`` solver steps and the final clamp. Three variants run on the same
backbone in the same process: flow matching audio-only, flow matching with the intention
ControlNet (text context computed once per intention, as in streaming, and timed separately),
and DDIM with ``ddim_steps`` steps. Weights are random (timing does not depend on them; the
zero-initialised layers are filled with small random values so no kernel sees all-zero
weights). The variants alternate over ``rounds`` rounds (drift on a shared machine hits them
alike); every turn after the first starts with ``switch_warmup`` untimed calls, so each
variant is timed warm, as a stream runs it. Reported: median wall-clock and process-CPU time
per chunk after warm-up, T_gen / T_motion, the flow-vs-DDIM speedup and the ControlNet
overhead, per dtype.

GPU (``device=cuda``): bf16, the whole chunk (conditioning + all solver steps) captured once
as a CUDA graph and replayed (``cuda_graphs=true``, default), or ``compile=true`` for
``torch.compile(mode="reduce-overhead")`` on the per-step network; eager timings are kept
as a reference (``eager_reference=true``).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from typing import Any

from proact.core.constants import DEFAULT_DDIM_STEPS, DEFAULT_FLOW_STEPS, DEFAULT_OVERLAP, DEFAULT_WINDOW, FPS
from proact.errors import ConfigError
from proact.eval.speed import run_suite

DEFAULTS: dict[str, Any] = {
    "preset": "small",
    "arch": {},  # DiTConfig overrides on top of the preset, e.g. arch={mlp_ratio: 2}
    "steps": DEFAULT_FLOW_STEPS,
    "ddim_steps": DEFAULT_DDIM_STEPS,
    "dtype": "fp32",  # fp32 | bf16 | fp16, or a list: [fp32, bf16]
    "device": "cpu",
    "compile": False,
    "cuda_graphs": True,
    "eager_reference": True,
    "window": DEFAULT_WINDOW,
    "overlap": DEFAULT_OVERLAP,
    "motion_dim": 75,
    "text_dim": 384,
    "text_tokens": 16,
    "batch": 1,
    "repeats": 7,
    "warmup": 2,
    "rounds": 3,  # the variants alternate over this many rounds of repeats / rounds each
    "switch_warmup": 1,  # untimed calls of a variant at the start of each later round
    "torch_threads": None,  # default: the harness's `threads`
    "seed": 0,
    "text_encoder": None,  # e.g. minilm: also time encoding one intention string
    "target_rtf_audio": 0.20,
    "target_rtf_controlnet": 0.35,
    "target_fm_vs_ddim": 3.8,
    "target_cn_overhead_gpu": 1.35,
    # an extra variant, the ControlNet with classifier-free guidance on its intention (a second
    # branch evaluation on every step before guidance_until); guidance=1 leaves it out
    "guidance": 3.0,
    "guidance_until": 0.3,
}

COLUMNS = ["dtype", "variant", "solver", "steps", "median_ms", "median_cpu_ms", "rtf"]


def _build(cfg: dict[str, Any], dtype, device):
    import torch

    from proact.motion.controlnet import ControlNetDiT
    from proact.motion.dit import DiT, preset_config

    torch.manual_seed(int(cfg["seed"]))
    arch = {"max_len": max(300, int(cfg["window"])), **dict(cfg.get("arch") or {})}
    base = DiT(preset_config(cfg["preset"], int(cfg["motion_dim"]), **arch))
    cn = ControlNetDiT(base, int(cfg["text_dim"]))
    with torch.no_grad():  # zero-initialised layers get small values: timing with live weights
        for p in cn.parameters():
            if p.dim() > 0 and p.abs().sum() == 0:
                p.normal_(0.0, 0.02)
    return base.to(device=device, dtype=dtype).eval(), cn.to(device=device, dtype=dtype).eval()


class _Chunk:
    """Callable generating one chunk; holds the static inputs (so it can be graph-captured)."""

    def __init__(self, cfg, base, cn, dtype, device, variant: str, solver: str) -> None:
        import torch

        g = torch.Generator(device="cpu").manual_seed(int(cfg["seed"]) + 1)
        B, W, l, D = int(cfg["batch"]), int(cfg["window"]), int(cfg["overlap"]), int(cfg["motion_dim"])
        mk = lambda *shape: torch.randn(*shape, generator=g).to(device=device, dtype=dtype)  # noqa: E731
        # as in StreamingGenerator: the solver state and the prefix stay fp32 around the network
        self.x0, self.audio = mk(B, W, D).float(), mk(B, W, base.cfg.audio_dim)
        self.prefix = mk(B, l, D).float() if l else None
        self.base, self.cn, self.variant, self.solver = base, cn, variant, solver
        self.steps = int(cfg["steps"] if solver == "euler" else cfg["ddim_steps"])
        self.ctx = self.null_ctx = None
        self.guidance, self.guidance_until = float(cfg["guidance"]), float(cfg["guidance_until"])
        if variant.startswith("controlnet"):
            text = mk(B, int(cfg["text_tokens"]), int(cfg["text_dim"]))
            with torch.inference_mode():
                self.ctx = cn.encode_text(text, None, W)  # once per intention, not per chunk
                if variant == "controlnet-guided":
                    self.null_ctx = cn.encode_text(mk(B, 2, int(cfg["text_dim"])), None, W)

    def __call__(self):
        from proact.motion.diffusion import ddim_sample
        from proact.motion.flow import euler_sample

        if self.ctx is None:
            v = self.base.velocity_fn(self.audio)
        elif self.null_ctx is None:
            v = self.cn.velocity_fn(self.audio, text_ctx=self.ctx)
        else:
            v = self.cn.velocity_fn(self.audio, text_ctx=self.ctx, guidance=self.guidance, null_ctx=self.null_ctx,
                                    guidance_until=self.guidance_until)
        if self.solver == "euler":
            return euler_sample(v, self.x0, steps=self.steps, prefix=self.prefix)
        return ddim_sample(v, self.x0, steps=self.steps, prefix=self.prefix)


def _cuda_graph(fn: Callable[[], Any]) -> Callable[[], Any]:
    """Capture ``fn`` (all its kernels) once; the returned callable replays it."""
    import torch

    s = torch.cuda.Stream()
    s.wait_stream(torch.cuda.current_stream())
    with torch.cuda.stream(s), torch.inference_mode():
        for _ in range(2):  # warm caches (time tables, cuBLAS handles) outside the capture
            fn()
    torch.cuda.current_stream().wait_stream(s)
    graph = torch.cuda.CUDAGraph()
    with torch.inference_mode(), torch.cuda.graph(graph):
        out = fn()
    torch.cuda.synchronize()

    def replay():
        graph.replay()
        return out

    return replay


def _timed(timer, fn, cfg, device, label):
    import torch

    def call():
        with torch.inference_mode():
            fn()
        if device.type == "cuda":
            torch.cuda.synchronize()

    return timer.median_time(call, repeats=int(cfg["repeats"]), warmup=int(cfg["warmup"]), label=label)


def run(cfg: dict[str, Any], timer) -> dict[str, Any]:
    import torch

    from proact.motion.streaming import resolve_dtype

    timer.limit_threads()
    threads = int(cfg["torch_threads"] or timer.threads)
    torch.set_num_threads(threads)
    device = torch.device(cfg["device"])
    if device.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError("speed generator: device=cuda but no CUDA device is available")
    dtypes = cfg["dtype"] if isinstance(cfg["dtype"], list) else [cfg["dtype"]]
    for d in dtypes:
        resolve_dtype(d)  # unknown names fail here, before any timing
    if int(cfg["overlap"]) >= int(cfg["window"]):
        raise ConfigError("speed generator: overlap must be smaller than window")
    t_motion = (int(cfg["window"]) - int(cfg["overlap"])) / FPS
    use_graphs = device.type == "cuda" and bool(cfg["cuda_graphs"]) and not bool(cfg["compile"])

    rows, summary = [], {"T_motion_s": t_motion, "torch_threads": threads, "device": str(device),
                         "weights": "random init (timing only)"}
    if device.type == "cuda":
        summary["gpu"] = torch.cuda.get_device_name(device)
    variants = [("audio-only", "euler"), ("controlnet", "euler"), ("audio-only", "ddim")]
    if float(cfg["guidance"]) != 1.0:
        variants.append(("controlnet-guided", "euler"))
    for dname in dtypes:
        dtype = resolve_dtype(dname, device)
        base, cn = _build(cfg, dtype, device)
        if cfg["compile"]:
            mode = "reduce-overhead" if device.type == "cuda" else None
            # the per-step networks of the prepared samplers (prefix cached: only new frames run)
            for obj, name in ((base, "forward_new"), (base, "forward_prepared"), (cn, "forward_fused")):
                setattr(obj, name, torch.compile(getattr(obj, name), mode=mode, dynamic=False))
        med: dict[tuple[str, str], float] = {}
        mode = "cuda-graph" if use_graphs else ("compiled" if cfg["compile"] else "eager")
        timed: list[tuple[str, str, int, str, Any]] = []  # (variant, solver, steps, mode, callable)
        for variant, solver in variants:
            chunk = _Chunk(cfg, base, cn, dtype, device, variant, solver)
            if variant == "controlnet-guided" and use_graphs:
                # which steps are guided is read on the host: not capturable, timed eagerly
                timed.append((variant, solver, chunk.steps, "eager", chunk))
                continue
            if use_graphs and cfg["eager_reference"]:
                timed.append((variant, solver, chunk.steps, "eager", chunk))
            timed.append((variant, solver, chunk.steps, mode, _cuda_graph(chunk) if use_graphs else chunk))
        # the variants take turns in `rounds` rounds, so a slow drift of the machine (other
        # jobs, clocks) lands on every variant alike and the ratios stay fair
        rounds = max(1, int(cfg["rounds"]))
        per_round = max(1, -(-int(cfg["repeats"]) // rounds))
        wall: dict[int, list[float]] = {i: [] for i in range(len(timed))}
        cpu: dict[int, list[float]] = {i: [] for i in range(len(timed))}
        for r in range(rounds):
            for i, (variant, solver, steps, m, fn) in enumerate(timed):
                # after another variant ran, its weights and buffers are out of the caches; a
                # streaming generator runs one variant chunk after chunk, so each turn starts
                # with `switch_warmup` untimed calls (without them the short FM chunk, not
                # DDIM's long loop, pays the refill: FM vs DDIM 3.6x vs 4.2x unalternated)
                warm = int(cfg["warmup"]) if r == 0 else int(cfg["switch_warmup"])
                rc = {**cfg, "repeats": per_round, "warmup": warm}
                rec = _timed(timer, fn, rc, device, f"{dname} {variant} {solver}-{steps} {m} (round {r + 1}/{rounds})")
                wall[i] += rec["samples_s"]
                cpu[i] += rec["samples_cpu_s"]
        per_round_med: dict[tuple[str, str], list[float]] = {}
        for i, (variant, solver, steps, m, _) in enumerate(timed):
            w, c = statistics.median(wall[i]), statistics.median(cpu[i])
            med[(variant, solver)] = w  # a variant's eager reference comes first: its main mode wins
            per_round_med[(variant, solver)] = [statistics.median(wall[i][j:j + per_round])
                                                for j in range(0, len(wall[i]), per_round)]
            rows.append(dict(dtype=str(dname), variant=variant, solver=solver, steps=steps, mode=m,
                             median_ms=1e3 * w, median_cpu_ms=1e3 * c, rtf=w / t_motion, samples=len(wall[i])))
        del timed
        fm, fmc, dd = med[("audio-only", "euler")], med[("controlnet", "euler")], med[("audio-only", "ddim")]
        s = {
            "rtf_audio": fm / t_motion,
            "rtf_controlnet": fmc / t_motion,
            "fm_vs_ddim_speedup": dd / fm,
            "controlnet_overhead": fmc / fm,
        }
        if rounds > 1:  # how far the host moves the ratio: one ratio of medians per round
            per = [d / f for f, d in zip(per_round_med[("audio-only", "euler")], per_round_med[("audio-only", "ddim")],
                                        strict=True)]
            s["fm_vs_ddim_round_min"], s["fm_vs_ddim_round_max"] = min(per), max(per)
        if ("controlnet-guided", "euler") in med:
            s["rtf_controlnet_guided"] = med[("controlnet-guided", "euler")] / t_motion
            s["guidance_overhead_vs_controlnet"] = med[("controlnet-guided", "euler")] / fmc
        s["meets_rtf_audio"] = s["rtf_audio"] <= float(cfg["target_rtf_audio"])
        s["meets_rtf_controlnet"] = s["rtf_controlnet"] <= float(cfg["target_rtf_controlnet"])
        s["meets_fm_vs_ddim"] = s["fm_vs_ddim_speedup"] >= float(cfg["target_fm_vs_ddim"])
        if device.type == "cuda":
            s["meets_cn_overhead_gpu"] = s["controlnet_overhead"] <= float(cfg["target_cn_overhead_gpu"])
        for k, v in s.items():
            summary[f"{dname}.{k}"] = v
        del base, cn
        if device.type == "cuda":
            torch.cuda.empty_cache()

    if cfg.get("text_encoder"):
        from proact.motion.text import build_text_encoder

        enc = build_text_encoder(str(cfg["text_encoder"]), device=str(device))
        texts = iter(f"The person waves the right hand, variant {i}." for i in range(10_000))
        rec = timer.median_time(lambda: enc.encode([next(texts)]), repeats=int(cfg["repeats"]), warmup=1,
                                label=f"text encoder {cfg['text_encoder']} (once per intention)")
        summary["text_encode_ms_per_intention"] = 1e3 * rec["median_s"]

    return {"rows": rows, "columns": COLUMNS + ["mode"], "summary": summary,
            "note": "T_gen per chunk of window-overlap new frames; ControlNet text context computed once per "
                    "intention outside the chunk; random-init weights."}


def _smoke() -> None:  # pragma: no cover - manual check: python -m proact.eval.speed_generator

    doc = run_suite("generator", {"preset": "tiny", "steps": 4, "ddim_steps": 8, "repeats": 2, "warmup": 1,
                                  "out_dir": "outputs/speed/generator_smoke"})
    print(doc["result"]["summary"])


if __name__ == "__main__":  # pragma: no cover
    t0 = time.perf_counter()
    _smoke()
    print(f"{time.perf_counter() - t0:.1f} s")
