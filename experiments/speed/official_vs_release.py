"""Per 1 s of motion on one CPU core: proact's streaming path vs the release's server path, on
the same network (the authors' released architecture at its released size, random weights).

    PYTHONPATH=. python experiments/speed/official_vs_release.py [repeats] [out.json]

* release: :class:`proact.motion.official.sampler.ReleaseServerStream`, the server's loop:
  every window of ``new`` new frames (60 = the 2 s windows of the server's usage line; 120 =
  its 4 s default) re-samples the whole 150-frame window, 50 Euler steps, the cached
  trajectory as the prior, the plain forward at every step (their code's cost).
* proact: :class:`proact.motion.streaming.StreamingGenerator` on the same
  :class:`~proact.motion.official.OfficialFlowNet`, 50 Euler steps, the cached frames clamped:
  60-frame windows with 30 cached (proact's 1 s chunks) and 150-frame windows with 30 cached
  (the released window, 4 s chunks); ``plain`` calls the network's plain forward at every step
  (``OfficialFlowNet.prepared = False``, the path before this change), ``prepared`` its
  prepared velocity (proact/motion/official/fast.py: per-window work once, the block
  modulations of many steps in one GEMM, the overlapping frames' modulations reused across
  windows; equal to plain bit for bit in the tests).
* bf16 rows: both paths with the network in bf16 (this CPU has AVX512-BF16 dot products),
  the solver state in fp32: not the same arithmetic, shown for scale only.

ms per 1 s = process CPU time of one window x 30 / its new frames. Every path is warmed up by
two untimed windows (the prepared path reuses rows from its third window on), then the paths
alternate window by window for ``repeats`` rounds (drift on a shared machine hits all of them);
the medians are reported.
"""

from __future__ import annotations

import copy
import json
import os
import platform
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

FPS, WINDOW, STEPS = 30, 150, 50


def released_net():
    from proact.motion.official import OfficialConfig, build_official_net

    torch.manual_seed(0)
    cfg = OfficialConfig(
        width=512, motion_dim=31, time_dim=1280, max_len=WINDOW, depth=6, stream_dim=181, heads=8
    )
    net = build_official_net(cfg.to_dict(), flow=True, state=1).eval()
    with torch.no_grad():  # random weights with the zero-initialised paths non-zero
        for p in net.parameters():
            p.add_(torch.randn_like(p) * 0.02)
    return net


class _Proact:
    """One StreamingGenerator stream; each call runs the next window."""

    def __init__(
        self, net, window: int, overlap: int, prepared: bool, feats: np.ndarray, dtype=torch.float32
    ):
        from proact.motion.streaming import StreamingGenerator

        self.net, self.prepared, self.feats, self.pos = net, prepared, feats, 0
        self.new = window - overlap
        self.gen = StreamingGenerator(net, window=window, overlap=overlap, steps=STEPS, seed=0, dtype=dtype)

    def __call__(self) -> float:
        self.net.prepared = self.prepared
        a = self.pos
        t = time.process_time()
        self.gen.step(self.feats[a : a + self.new, 0], self.feats[a : a + self.new, 1])
        self.pos += self.new
        return (time.process_time() - t) * 1e3 * FPS / self.new


class _Release:
    """One ReleaseServerStream; each call runs the next window of ``new`` frames."""

    def __init__(self, net, new: int, feats: np.ndarray, dtype=torch.float32):
        from proact.motion.official import OfficialGestureNet
        from proact.motion.official.sampler import ReleaseServerStream

        self.new, self.feats, self.pos, self.dtype = new, feats, 0, dtype

        def velocity_for(audio):  # the server's call: state 1 on every frame, the release's steps
            state = torch.ones(1, audio.shape[1], dtype=torch.long)
            a = audio.to(dtype)
            return lambda x, s, keep: OfficialGestureNet.forward(net, x.to(dtype), s, a, state).float()

        self.stream = ReleaseServerStream(velocity_for, WINDOW, net.cfg.motion_dim, steps=STEPS)

    def __call__(self) -> float:
        a, n = self.pos, self.new
        audio = torch.from_numpy(self.feats[a : a + n].reshape(1, n, -1))
        t = time.process_time()
        self.stream.step(audio)
        self.pos += n
        return (time.process_time() - t) * 1e3 * FPS / n


def paths(net, net16, feats: np.ndarray) -> dict[str, Callable[[], float]]:
    return {
        "proact_60_30_plain": _Proact(net, 60, 30, False, feats),
        "proact_60_30_prepared": _Proact(net, 60, 30, True, feats),
        "proact_150_30_prepared": _Proact(net, 150, 30, True, feats),
        "release_2s": _Release(net, 60, feats),
        "release_4s": _Release(net, 120, feats),
        "bf16_proact_60_30_prepared": _Proact(net16, 60, 30, True, feats, torch.bfloat16),
        "bf16_release_4s": _Release(net16, 120, feats, torch.bfloat16),
    }


def machine() -> str:
    model = next(
        (ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?"
    )
    return (
        f"{model}, {os.cpu_count()} cores, {platform.machine()}, torch {torch.__version__}, one torch thread "
        "(the project's 2-core CPU container, shared with other jobs)"
    )


def main(repeats: int = 3, out: str | None = None, warmup: int = 2) -> dict[str, Any]:
    torch.set_num_threads(1)
    net = released_net()
    net16 = copy.deepcopy(net).to(torch.bfloat16)
    feats = (
        np.random.default_rng(0)
        .standard_normal((WINDOW * (warmup + repeats + 2) * 5, 2, 181))
        .astype(np.float32)
    )
    runs = paths(net, net16, feats)
    samples: dict[str, list[float]] = {k: [] for k in runs}
    load = [os.getloadavg()[0]]
    with torch.inference_mode():
        for rnd in range(warmup + repeats):
            for name, run in runs.items():
                ms = run()
                if rnd >= warmup:
                    samples[name].append(ms)
    load.append(os.getloadavg()[0])
    med = {k: float(np.median(v)) for k, v in samples.items()}
    result = {
        "machine": machine(),
        "load_average_start_end": load,
        "repeats": repeats,
        "warmup_windows": warmup,
        "cpu_ms_per_s": samples,
        "median_cpu_ms_per_s": med,
        "speedup_vs_release_4s": {k: med["release_4s"] / v for k, v in med.items()},
        "speedup_vs_release_2s": {k: med["release_2s"] / v for k, v in med.items()},
        "note": "process CPU ms per 1 s of motion, released size (46.55 M), random weights, 50 Euler steps",
    }
    print(json.dumps(result, indent=1))
    return report(result, summary(result), out)


def report(result: dict[str, Any], table: str, out: str | None) -> dict[str, Any]:
    """Print the summary table and write the JSON (shared with official_streams.py)."""
    print(table)
    if out:
        with open(out, "w") as f:
            json.dump(result, f, indent=1)
    return result


def summary(r: dict[str, Any]) -> str:
    """The medians as a Markdown table (what README.md quotes)."""
    lines = [
        f"{r['machine']}; load average {r['load_average_start_end'][0]:.1f} -> {r['load_average_start_end'][1]:.1f}",
        "",
        "| path | CPU ms per 1 s (median) | vs the release's 4 s loop | vs its 2 s loop |",
        "|---|---|---|---|",
    ]
    for k, v in r["median_cpu_ms_per_s"].items():
        lines.append(
            f"| {k} | {v:,.0f} | {r['speedup_vs_release_4s'][k]:.2f}x | {r['speedup_vs_release_2s'][k]:.2f}x |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3, sys.argv[2] if len(sys.argv) > 2 else None)
