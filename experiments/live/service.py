"""The motion service under load: N WebSocket clients for a whole wall-clock session.

    .venv/bin/python experiments/live/service.py seconds=600 clients=4 out=experiments/live/runs/service_600s

Starts ``python -m proact.runtime serve`` (small preset, 50 steps, causal features, the
measured budget, a synthesised session) in a subprocess on 127.0.0.1, connects ``clients``
readers for the whole session (``stall`` of them stop reading for ``stall_s`` after their
first frame), then sends SIGTERM and collects: per client frames received, lost (sequence
gaps) and the inter-arrival times; from the service its report (late chunks = generator
stalls, dropped frames, latency) and /health's per-client drop counts.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
for p in (REPO, REPO / "experiments" / "live"):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))

import numpy as np  # noqa: E402
from latency import export_untrained  # noqa: E402

from proact.cli import parse_overrides, run_cli  # noqa: E402

DEFAULTS = {
    "seconds": 600.0,
    "clients": 4,
    "stall": 0,
    "stall_s": 10.0,
    "port": 8770,
    "preset": "small",
    "steps": 50,
    "chunk_frames": 30,
    "compile": False,
    "out": "experiments/live/runs/service",
}


def main(argv: list[str] | None = None) -> int:
    import httpx

    from proact.runtime.receive import receive_ws

    cfg = parse_overrides(sys.argv[1:] if argv is None else argv, DEFAULTS)
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    ckpt = export_untrained(out / "model.pt", str(cfg["preset"]), "causal")
    port = int(cfg["port"])
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "proact.runtime",
            "serve",
            f"ckpt={ckpt}",
            f"session=synth:{cfg['seconds']}",
            f"port={port}",
            f"steps={cfg['steps']}",
            f"chunk_frames={cfg['chunk_frames']}",
            f"compile={str(bool(cfg['compile'])).lower()}",
            f"out={out / 'service'}",
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=open(out / "service.log", "w"),
        stderr=subprocess.STDOUT,
    )
    url = f"ws://127.0.0.1:{port}/motion"
    for _ in range(1200):  # a compiled generator warms up for minutes
        try:
            httpx.get(f"http://127.0.0.1:{port}/health", timeout=2.0)
            break
        except httpx.HTTPError:
            time.sleep(0.5)
    load0 = os.getloadavg()

    async def readers():
        n, k = int(cfg["clients"]), int(cfg["stall"])
        wait = 600.0 if cfg["compile"] else 30.0
        return await asyncio.gather(
            *[
                receive_ws(url, 0, timeout_s=wait, stall_s=float(cfg["stall_s"]) if i < k else 0.0)
                for i in range(n)
            ]
        )

    res = asyncio.run(readers())
    health = httpx.get(f"http://127.0.0.1:{port}/health", timeout=5.0).json()
    proc.send_signal(signal.SIGTERM)
    rc = proc.wait(timeout=60)
    rep = json.loads((out / "service" / "results.json").read_text())
    clients = []
    for i, r in enumerate(res):
        gaps = np.diff(np.asarray(r["time"])) if len(r["time"]) > 1 else np.zeros(1)
        clients.append(
            {
                "client": i,
                "stalled": i < int(cfg["stall"]),
                "received": r["received"],
                "lost": r["lost"],
                "ended": r["ended"],
                "fps": (r["received"] - 1) / (r["time"][-1] - r["time"][0]) if len(r["time"]) > 1 else None,
                "arrival_gap_p99_ms": float(np.percentile(gaps, 99) * 1e3),
                "arrival_gap_max_ms": float(gaps.max() * 1e3),
            }
        )
    rt = rep["runtime"] or {}
    summary = {
        "config": cfg,
        "exit_code": rc,
        "clients": clients,
        "health_clients": health["clients"],
        "late_chunks": rt.get("late_chunks"),
        "chunks": rt.get("chunks"),
        "dropped_frames": rt.get("dropped_frames"),
        "frames_published": rt.get("frames_published"),
        "latency_median_s": rt.get("latency_median_s"),
        "latency_p95_s": rt.get("latency_p95_s"),
        "budget_s": rt.get("budget_s"),
        "gen_ms_median": rt.get("gen_ms_median"),
        "gen_ms_p95": rt.get("gen_ms_p95"),
        "machine": {"cpus": os.cpu_count(), "loadavg_before": load0, "loadavg_after": os.getloadavg()},
    }
    (out / "results.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    run_cli(main)
