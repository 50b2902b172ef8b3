"""``python -m proact.runtime COMMAND [key=value ...]``.

Commands::

    check         deployment check: session -> both systems -> simulated G1 -> pass/fail report
                  session=<folder>|synth:<seconds> ckpt=<model.pt> [controlnet=<model.pt>]
                  [cognitive=heuristic|none|full|no_motivation|direct_llm|no_encoder]
                  [llm.base_url=... llm.model=... llm.api_key_env=...] [clock=fast|wall]
                  [steps=50] [budget_s=1.0] [threshold.<name>=<value>] [sim.<field>=<value>] [out=...]
                  [robot=g1_23dof|g1_29dof] (configs/robot/; the 29-DoF MJCF: $PROACT_G1_29DOF_MJCF,
                  else g1_29dof.xml beside $PROACT_G1_MJCF) [features=auto|proact|official]
                  (auto: the layout the checkpoint records; another is refused). The authors' imported
                  model (data_prep/import_official_model.py) runs as it is; its Dex3 hand values go to
                  <out>/hands.npy. Their imported ControlNet: ckpt=<audio model.pt> controlnet=<controlnet.pt>
                  streams the text branch with the planner's intentions (a pair that does not belong
                  together is refused: architecture, shapes, the backbone's hash); its caption encoder is
                  the import's record (the release's CLIP ViT-B/32, 512-d: a local copy offline;
                  proact's 384-d MiniLM does not fit it and the checkpoint has no projection)
                  [waive=<figure>,...]  figures allowed to read "not measured" (listed in the report)
    run           the live-style runtime on the wall clock, streaming BVH to a local socket
                  and a file: session=... ckpt=... [port=0] [seconds=...] [out=...]
    make-session  write a synthetic recorded session: out=<folder> seconds=600 [seed=0]
    record-study  videos of the user study's settings a-d from one session (proact.runtime.study):
                  session=... ckpt=... controlnet=... [configs=speech_only,motion,planner,full]
                  [llm.model=... llm.base_url=...] (without a model c/d use the flagged heuristic) [out=...]
    serve         the motion service: FastAPI/uvicorn, WebSocket /motion, HTTP /health /audio /intention
                  /interrupt (proact.runtime.serve): ckpt=... [session=live:600] [host=127.0.0.1 port=8765]
                  [chunk_frames=15] [barge_in=true] [max_queue=60] [protocol=proact|official]
                  [official_stats=<stats.npz>] [max_body_bytes=...] (configs/runtime/serve.yaml)
    analyse       user-study statistics (python -m proact.analysis analyse): observer_sheet=... observer_key=...
                  participant_sheet=... participant_key=... [out=...] (or the older pairwise=<csv> likert=<csv>)

``session=synth:60`` synthesises a 60 s recorded session on the fly (seeded, deterministic).
"""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import Any

from proact.analysis.__main__ import main as analyse_main
from proact.cli import dispatch, parse_command
from proact.errors import ConfigError
from proact.runtime.check import FIGURES, parse_waivers, run_check, thresholds_from
from proact.runtime.factories import (
    RetargetedGenerator as RetargetedGenerator,  # re-exported: it moved to the factories
)
from proact.runtime.factories import (
    build_cognitive,
    load_robot_generator,
    load_session,
    load_stream_generator,
    runtime_config,
)
from proact.runtime.load import describe as describe_load
from proact.runtime.loop import DualSystemRuntime
from proact.runtime.session import live_session, synthesize_session
from proact.runtime.sinks import BVHFileSink, BVHSocketSink, LoggingVerbalSink, RecorderSink

log = logging.getLogger("proact.runtime")

# each command's defaults: configs/runtime/<command>.yaml (check, run and record-study
# start from configs/runtime/common.yaml); llm./threshold./sim. keys fill those groups


def _generator(ckpt: str, cfg: dict) -> Any:
    """The streaming generator of ``run`` and ``serve`` (:func:`load_stream_generator`)."""
    return load_stream_generator(ckpt, cfg)


def cmd_check(argv: list[str]) -> int:
    cfg = parse_command(argv, "runtime/check")
    waive = parse_waivers(cfg["waive"])
    unknown = set(waive) - set(FIGURES)
    if unknown:
        raise ConfigError(f"waive: unknown figure(s) {sorted(unknown)}; known: {', '.join(FIGURES)}")
    session = load_session(cfg["session"], int(cfg["seed"]))
    gen = load_robot_generator(cfg)
    cognitive = build_cognitive(cfg["cognitive"], session.scenario, cfg["llm"])
    rcfg = runtime_config(cfg)
    # empty sim: the meshes follow render; robot= picks the G1 (sim.robot= may name it too)
    sim_cfg = {
        "robot": str(cfg["robot"]),
        **(dict(cfg["sim"]) if cfg["sim"] else {"meshes": bool(cfg["render"])}),
    }
    res = run_check(
        gen,
        session,
        cfg["out"],
        cognitive=cognitive,
        cognitive_name=str(cfg["cognitive"]),
        ckpt=str(cfg["controlnet"] or cfg["ckpt"]),
        thresholds=thresholds_from(cfg["threshold"]),
        runtime_cfg=rcfg,
        sim_cfg=sim_cfg,
        render=bool(cfg["render"]),
        waive=waive,
    )
    if hasattr(gen, "hands"):  # the release's Dex3 hand values: recorded, no hand to play them on
        import numpy as np

        np.save(Path(cfg["out"]) / "hands.npy", gen.hands())
    for r in res["checks"]:
        value = "not measured" if r["value"] is None else f"{r['value']:.4g}"
        print(f"  {r['status']:>14}  {r['id']}: {value} ({r['op']} {r['limit']:.4g})")
    ex = res["exercised"]
    print(
        f"exercised: {ex['frames_simulated']} frames, {ex['chunks_generated']} chunks, gestures "
        f"{ex['gesture_intents_injected']} injected / {ex['gesture_intents_executed']} executed, dialogue "
        f"{ex['dialogue_sent']} sent, locomotion {ex['locomotion_commanded']} commanded / "
        f"{ex['locomotion_executed']} executed"
    )
    load = res["load"]
    rows = load.get("rows") or {}
    print(
        describe_load(
            load,
            all(r["passed"] for r in rows.values()),
            all(r["passed_at_wall_time"] for r in rows.values()) if rows else None,
        )
    )
    print(f"deployment check {'PASSED' if res['passed'] else 'FAILED'}: {Path(cfg['out']) / 'REPORT.md'}")
    return 0 if res["passed"] else 1


def cmd_run(argv: list[str]) -> int:
    import numpy as np

    cfg = parse_command(argv, "runtime/run")
    session = load_session(cfg["session"], int(cfg["seed"]))
    ckpt = cfg["controlnet"] or cfg["ckpt"]
    if not ckpt:
        raise ConfigError("ckpt=<model.pt> is required")
    gen = _generator(ckpt, cfg)
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    rec = RecorderSink()
    sinks: list = [rec]
    if getattr(gen.motion_format, "kind", "") == "human_expmap":
        sock = BVHSocketSink(gen.motion_format, host=cfg["host"], port=int(cfg["port"]))
        print(
            f"streaming BVH on {sock.address[0]}:{sock.address[1]} (python -m proact.runtime.receive "
            f"host={sock.address[0]} port={sock.address[1]})",
            flush=True,
        )
        sinks += [sock, BVHFileSink(out / "motion.bvh", gen.motion_format)]
    rt = DualSystemRuntime(
        gen,
        session,
        build_cognitive(cfg["cognitive"], session.scenario, cfg["llm"]),
        motion_sinks=sinks,
        verbal_sink=LoggingVerbalSink(),
        cfg=runtime_config(cfg, clock="wall"),
    )
    rep = rt.run()
    np.save(out / "motion.npy", rec.frames())
    (out / "results.json").write_text(
        json.dumps(
            {
                "runtime": rep.summary(),
                "chunk_log": rep.chunk_log,
                "cycle_log": rep.cycle_log,
                "verbal": rep.verbal,
            },
            indent=1,
        )
    )
    s = rep.summary()
    (out / "REPORT.md").write_text(
        "# Runtime run\n\n| item | value |\n| --- | --- |\n"
        + "".join(f"| {k} | {v} |\n" for k, v in s.items())
    )
    print(json.dumps(s, indent=1))
    return 0


def cmd_make_session(argv: list[str]) -> int:
    cfg = parse_command(argv, "runtime/make_session")
    if not cfg["out"]:
        raise ConfigError("out=<folder> is required")
    path = synthesize_session(float(cfg["seconds"]), seed=int(cfg["seed"])).save(cfg["out"])
    print(f"wrote {path} ({cfg['seconds']} s)")
    return 0


def cmd_record_study(argv: list[str]) -> int:
    from proact.runtime.study import record_study

    cfg = parse_command(argv, "runtime/record_study")
    session = load_session(cfg["session"], int(cfg["seed"]))
    res = record_study(
        session,
        cfg["ckpt"],
        cfg["controlnet"],
        cfg["out"],
        configs=str(cfg["configs"]).split(","),
        cognitive=str(cfg["cognitive"]),
        llm=cfg["llm"],
        steps=int(cfg["steps"]),
        seconds=float(cfg["seconds"]) if cfg["seconds"] else None,
        seed=int(cfg["seed"]),
    )
    print(json.dumps({k: v["video"] for k, v in res["configs"].items()}, indent=1))
    if res["cognitive_stand_in"]:
        print("note: c/d planned by a stand-in (no llm.model given): not the paper's settings c and d")
    return 0


def cmd_serve(argv: list[str]) -> int:
    """The motion service (proact.runtime.serve) until the session ends or SIGINT/SIGTERM."""
    from proact.runtime.serve import ServeLimits, serve

    cfg = parse_command(argv, "runtime/serve")
    spec = str(cfg["session"])
    session = live_session(spec) if spec.startswith("live:") else load_session(spec, int(cfg["seed"]))
    ckpt = cfg["controlnet"] or cfg["ckpt"]
    if not ckpt:
        raise ConfigError("ckpt=<model.pt> is required")
    gen = _generator(ckpt, cfg)
    rt = DualSystemRuntime(
        gen,
        session,
        build_cognitive(cfg["cognitive"], session.scenario, cfg["llm"]),
        verbal_sink=LoggingVerbalSink(),
        cfg=runtime_config(cfg, clock="wall"),
    )

    protocol = str(cfg["protocol"])

    def ready(server: Any) -> None:
        ws = "/ws/motion?uid=<id>" if protocol == "official" else "/motion"
        print(
            f"motion service ({protocol} protocol) on http://{cfg['host']}:{cfg['port']} (WebSocket {ws})",
            flush=True,
        )

    state = serve(
        rt,
        ServeLimits.from_cfg(cfg),
        host=str(cfg["host"]),
        port=int(cfg["port"]),
        protocol=protocol,
        official_stats=cfg["official_stats"],
        on_ready=ready,
    )
    rep = state.get("report")
    summary = {
        "error": state.get("error"),
        "runtime": rep.summary() if rep is not None else None,
        "chunk_log": rep.chunk_log if rep is not None else [],
    }
    if cfg["out"]:
        Path(cfg["out"]).mkdir(parents=True, exist_ok=True)
        (Path(cfg["out"]) / "results.json").write_text(json.dumps(summary, indent=1, default=str))
    print(json.dumps(summary, indent=1, default=str))
    return 0 if state.get("error") is None else 1


def cmd_analyse(argv: list[str]) -> int:
    return analyse_main(["analyse", *argv])


COMMANDS = {
    "check": cmd_check,
    "run": cmd_run,
    "make-session": cmd_make_session,
    "record-study": cmd_record_study,
    "serve": cmd_serve,
    "analyse": cmd_analyse,
}


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    return dispatch(COMMANDS, args, __doc__)


if __name__ == "__main__":
    raise SystemExit(main())
