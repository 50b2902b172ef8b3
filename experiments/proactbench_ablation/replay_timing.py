"""Time the cassette replay of ProActBench (target: 40 cases x 3 repeats in <= 60 s on 2 cores).

``suite=official`` times the authors' 40 sessions; ``conditions=all`` records and replays
every condition (LLM and model-free) in one command.

1. Record a cassette against the real loopback OpenAI-compatible server
   (``proact.cognitive.llm.loopback``) answering with the scripted stand-in responder
   (``proact.bench.scripted``: NOT a model; its P/R mean nothing).
2. Replay it strictly (no server running) through the full CLI, in a fresh process, and
   time the replay phase and the whole command.

    python experiments/proactbench_ablation/replay_timing.py [conditions=full|all|a,b] [suite=proactbench_v1|official]
        [out=outputs/replay_timing] [rerecord=true]

Writes ``results.json`` and ``REPORT.md`` into ``out``.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    from proact.bench.__main__ import main as bench
    from proact.bench.scripted import scripted_responder
    from proact.cli import split_overrides
    from proact.cognitive.conditions import CONDITIONS
    from proact.cognitive.llm.loopback import LLMTestServer

    args = split_overrides(argv)
    conditions = args.get("conditions", "full")
    if conditions == "all":
        conditions = ",".join(CONDITIONS)
    suite = args.get("suite", "proactbench_v1")
    out = Path(args.get("out", "outputs/replay_timing"))
    cassette = out / "cassette"

    if not (cassette / "cassette.json").exists() or args.get("rerecord") == "true":
        t0 = time.perf_counter()
        with LLMTestServer(responder=scripted_responder) as srv:
            rc = bench(
                [
                    "proactbench",
                    "llm=openai",
                    f"base_url={srv.url}",
                    "model=loopback-test",
                    "token_unit=words",  # the loopback server counts whitespace words
                    f"cassette={cassette}",
                    "cassette_mode=record",
                    f"conditions={conditions}",
                    "repeats=3",
                    f"suite={suite}",
                    f"out={out / 'recorded'}",
                    "plots=false",
                ]
            )
            n_req = len(srv.requests)
        if rc:
            return rc
        record_s = time.perf_counter() - t0
    else:
        record_s, n_req = None, None
    t0 = time.perf_counter()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "proact.bench",
            "proactbench",
            "llm=replay",
            f"cassette={cassette}",
            f"conditions={conditions}",
            "repeats=3",
            f"suite={suite}",
            f"out={out / 'replayed'}",
            "plots=false",
        ],
        capture_output=True,
        text=True,
    )
    command_s = time.perf_counter() - t0
    if proc.returncode:
        print(proc.stdout, proc.stderr)
        return proc.returncode
    run = json.loads((out / "replayed" / "run.json").read_text())
    same = (
        all(
            (out / "recorded" / "logs" / f"{c}.jsonl").read_text().splitlines()[1:]
            == (out / "replayed" / "logs" / f"{c}.jsonl").read_text().splitlines()[1:]
            for c in conditions.split(",")
        )
        if (out / "recorded").exists()
        else None
    )
    res = {
        "conditions": conditions.split(","),
        "suite": suite,
        "cases": 40,
        "repeats": 3,
        "cycles": run["timing"].get("cycles"),
        "replay_wall_s": run["timing"]["replay_wall_s"],
        "command_wall_s": command_s,
        "mean_cycle_wall_ms": run["timing"]["mean_cycle_wall_ms"],
        "record_wall_s": record_s,
        "recorded_requests": n_req,
        "replay_logs_identical_to_recording": same,
        "target_s": 60.0,
        "machine": {
            "cpus": os.cpu_count(),
            "platform": platform.platform(),
            "python": platform.python_version(),
        },
    }
    res["meets_target"] = res["command_wall_s"] <= res["target_s"]
    (out / "results.json").write_text(json.dumps(res, indent=1) + "\n")
    (out / "REPORT.md").write_text(
        "# ProActBench cassette replay timing\n\n"
        f"Suite {suite}, conditions {conditions}, 40 cases x 3 repeats, strict replay without a server, on "
        f"{res['machine']['cpus']} CPUs.\n\n| measure | value |\n|---|---|\n"
        f"| replay phase | {res['replay_wall_s']:.1f} s |\n| whole command (startup, replay, scoring, report) "
        f"| {command_s:.1f} s |\n| target | <= 60 s |\n| mean cycle wall time | {res['mean_cycle_wall_ms']:.2f} ms |\n"
        f"| recording against the loopback server | {record_s and f'{record_s:.0f} s'} ({n_req} requests) |\n"
        f"| replayed logs identical to the recording | {same} |\n"
    )
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
