"""Per 1 s of motion on one CPU core: proact's streaming path vs the release's server path, on
the same network (the authors' released architecture at its released size, random weights).

    PYTHONPATH=. python experiments/speed/official_vs_release.py [repeats] [out.json]

* release: :class:`proact.motion.official.sampler.ReleaseServerStream`, the server's loop:
  every window of ``release_new`` new frames (60 = the 2 s windows of the server's usage line;
  120 = its 4 s default) re-samples the whole 150-frame window, 50 Euler steps, the cached
  trajectory as the prior. ms per 1 s = window time x 30 / release_new.
* proact: :class:`proact.motion.streaming.StreamingGenerator` on the same
  :class:`~proact.motion.official.OfficialFlowNet`: 60-frame windows, 30 cached frames clamped,
  30 new, 50 Euler steps; one step() = 1 s. The released network has no KV prefix cache (its
  conv module sees the neighbouring frames), so every step runs all 60 frames.
Timings alternate between the paths (drift on a shared machine hits both), after one warm call.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import torch


def main(repeats: int = 2, out: str | None = None) -> dict:
    from proact.motion.official import OfficialConfig, OfficialGestureNet, build_official_net
    from proact.motion.official.sampler import ReleaseServerStream
    from proact.motion.streaming import StreamingGenerator

    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = OfficialConfig(width=512, motion_dim=31, time_dim=1280, max_len=150, depth=6, stream_dim=181, heads=8)
    net = build_official_net(cfg.to_dict(), flow=True, state=1).eval()
    with torch.no_grad():  # random weights with the zero-initialised paths non-zero
        for p in net.parameters():
            p.add_(torch.randn_like(p) * 0.02)
    rng = np.random.default_rng(0)
    feats = rng.standard_normal((30 * 12, 2, 181)).astype(np.float32)
    gen = StreamingGenerator(net, window=60, overlap=30, steps=50, seed=0)

    def velocity_for(audio):  # the server's call: state 1 on every frame, the release's steps
        return lambda x, s, keep: OfficialGestureNet.forward(net, x, s, audio, torch.ones(1, x.shape[1], dtype=torch.long))

    results: dict = {"proact_ms_per_s": [], "release_ms_per_s": {}}
    streams = {n: ReleaseServerStream(velocity_for, 150, 31, steps=50) for n in (60, 120)}
    pos = {"proact": 0, 60: 0, 120: 0}
    with torch.inference_mode():
        for rep in range(repeats + 1):
            t = time.process_time()
            a = pos["proact"]
            gen.step(feats[a:a + 30, 0], feats[a:a + 30, 1])
            pos["proact"] += 30
            if rep:
                results["proact_ms_per_s"].append((time.process_time() - t) * 1e3)
            for n, st in streams.items():
                a = pos[n]
                audio = torch.from_numpy(feats[a:a + n].reshape(1, n, 362))
                t = time.process_time()
                st.step(audio)
                pos[n] += n
                if rep:
                    results["release_ms_per_s"].setdefault(str(n), []).append((time.process_time() - t) * 1e3 * 30 / n)
    med = {"proact": float(np.median(results["proact_ms_per_s"]))}
    med.update({f"release_{k}": float(np.median(v)) for k, v in results["release_ms_per_s"].items()})
    results["median_cpu_ms_per_s"] = med
    results["speedup_vs_release"] = {k: med[k] / med["proact"] for k in med if k != "proact"}
    results["note"] = "process CPU ms per 1 s of motion, one torch thread, released size (46.55 M), random weights"
    print(json.dumps(results, indent=1))
    if out:
        with open(out, "w") as f:
            json.dump(results, f, indent=1)
    return results


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2, sys.argv[2] if len(sys.argv) > 2 else None)
