"""`make demo` / `python -m proact.demo`: the main job end to end on the built-in corpus.

prepare synthdyad -> render clips -> train the backbone and the ControlNet -> train the
evaluation models -> evaluate motion -> speed benchmarks -> ProActBench baselines ->
deployment check on the simulated G1 -> ``outputs/demo/REPORT.md``.

Every step is one of the project's own commands, run as a subprocess exactly as a user
would type it (so the demo also proves the CLIs); each step's folder keeps its
``results.json`` and ``REPORT.md``/``summary.md``. ``quick=true`` shrinks every step to
a smoke run (the tests use it).
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from proact.audio.wav import load_wav
from proact.cli import parse_command
from proact.data.clips import ClipDataset
from proact.render import render_motion


@dataclass
class Step:
    name: str
    argv: list[str]
    out: Path | None = None  # the step's own output folder (for the report)
    summary: str = "REPORT.md"
    # exit codes that mean "the step ran"; the deployment check exits 1 on a FAIL verdict,
    # which is a result to report, not a broken pipeline
    ok_codes: tuple[int, ...] = (0,)
    # run on the machine's second core beside the steps that follow (the side lane: one such
    # step at a time, in order, its output in <out>/<step>.log); the main sequence and the
    # side lane are both single-threaded training jobs, so together they fill two cores
    beside: bool = False
    # wait for the side lane to finish first: the step reads its models, or times something
    joins: bool = False


def _py(*args: str) -> list[str]:
    return [sys.executable, *args]


def _runs(out: Path) -> tuple[Path, Path, Path, Path]:
    """The training runs' folders: backbone, ControlNet, FGD autoencoder, retrieval model."""
    return out / "train_backbone", out / "train_controlnet", out / "train_fgd_ae", out / "train_retrieval"


def _train_steps(cfg: dict, out: Path, data: Path, quick: bool) -> list[Step]:
    """Prepare the corpus, render clips, train the four models."""
    tr = ["debug=fast_dev"] if quick else []
    bb, cn, ae, rt = _runs(out)
    # 160 text clips: every one of the 16 gestures gets a val and a test instance
    n_clips = ["n_clips=24", "n_text_clips=160"] if quick else []
    return [
        Step(
            "prepare synthdyad",
            _py("data_prep/prepare_synthetic.py", f"out={data}", f"seed={cfg['seed']}", *n_clips),
            data,
            "synthdyad_summary.md",
        ),
        Step(
            "render clips",
            _py("-m", "proact.demo", "render", f"data={data}", f"out={out / 'clips'}"),
            out / "clips",
        ),
        Step(
            "train FGD autoencoder",
            _py("-m", "proact.train", "stage=fgd_ae", f"paths.data_dir={data}", f"hydra.run.dir={ae}", *tr),
            ae,
            "summary.md",
            beside=True,
        ),
        Step(
            "train retrieval model",
            _py(
                "-m", "proact.train", "stage=retrieval", f"paths.data_dir={data}", f"hydra.run.dir={rt}", *tr
            ),
            rt,
            "summary.md",
            beside=True,
        ),
        Step(
            "train backbone",
            _py("-m", "proact.train", f"paths.data_dir={data}", f"hydra.run.dir={bb}", *tr),
            bb,
            "summary.md",
        ),
        Step(
            "train ControlNet",
            _py(
                "-m",
                "proact.train",
                "stage=controlnet",
                f"backbone_ckpt={bb / 'model.pt'}",
                f"paths.data_dir={data}",
                f"hydra.run.dir={cn}",
                *tr,
            ),
            cn,
            "summary.md",
        ),
    ]


def _measure_steps(cfg: dict, out: Path, data: Path, quick: bool) -> list[Step]:
    """Evaluate motion, the speed suites, the ProActBench baselines and the deployment check."""
    bb, cn, ae, rt = _runs(out)
    return [
        Step(
            "evaluate motion",
            _py(
                "-m",
                "proact.eval",
                "motion",
                f"ckpt={bb / 'model.pt'}",
                f"controlnet={cn / 'model.pt'}",
                f"fgd_ae={ae / 'model.pt'}",
                f"retrieval={rt / 'model.pt'}",
                f"data={data / 'synthdyad'}",
                f"text_data={data / 'synthdyad_text'}",
                f"out={out / 'eval_motion'}",
                # 2 test instances of each of the 16 gestures (the split holds 4);
                # the guided ControlNet row beside the unguided one
                "guidance=3",
                "guidance_until=0.3",
                *(["seeds=1", "max_clips=4"] if quick else ["max_text_clips=32"]),
            ),
            out / "eval_motion",
            joins=True,
        ),
        Step(
            "speed: features",
            _py(
                "-m",
                "proact.eval",
                "speed",
                "suite=features",
                f"out_dir={out / 'speed_features'}",
                *(["duration_s=5", "repeats=1", "warmup=0"] if quick else []),
            ),
            out / "speed_features",
        ),
        Step(
            "speed: generator",
            _py(
                "-m",
                "proact.eval",
                "speed",
                "suite=generator",
                f"out_dir={out / 'speed_generator'}",
                *(["repeats=1", "warmup=0", "steps=4", "ddim_steps=8"] if quick else []),
            ),
            out / "speed_generator",
        ),
        Step(
            "ProActBench baselines",
            _py(
                "-m", "proact.bench", "proactbench", f"out={out / 'bench'}", *(["repeats=1"] if quick else [])
            ),
            out / "bench",
        ),
        Step(
            "deployment check",
            _py(
                "-m",
                "proact.runtime",
                "check",
                f"session=synth:{cfg['check_seconds']}",
                f"ckpt={bb / 'model.pt'}",
                f"controlnet={cn / 'model.pt'}",
                "cognitive=heuristic",
                f"out={out / 'check'}",
                *(["steps=4"] if quick else []),
            ),
            out / "check",
            ok_codes=(0, 1),
        ),
    ]


def plan(cfg: dict) -> list[Step]:
    """The demo's steps in order (``steps=all``, or the named ones)."""
    out, data, quick = Path(cfg["out"]), Path(cfg["data"]), bool(cfg["quick"])
    steps = [*_train_steps(cfg, out, data, quick), *_measure_steps(cfg, out, data, quick)]
    if cfg["steps"] != "all":
        keep = set(str(cfg["steps"]).split(","))
        steps = [s for s in steps if s.name.split(":")[0].split()[0] in keep or s.name in keep]
    return steps


def _run_step(st: Step, env: dict, label: str, log: Path | None = None) -> dict:
    """One step as a subprocess (its output to ``log`` when given); its result row."""
    where = f" (beside; log: {log})" if log else ""
    print(f"\n=== {label} {st.name}{where}: {shlex.join(st.argv[1:])}", flush=True)
    t0 = time.perf_counter()
    if log is None:
        rc = subprocess.call(st.argv, env=env)
    else:
        with open(log, "w") as f:
            rc = subprocess.call(st.argv, env=env, stdout=f, stderr=subprocess.STDOUT)
    dt = time.perf_counter() - t0
    verdict = "ok" if rc == 0 else "ran, verdict FAIL" if rc in st.ok_codes else f"FAILED (exit {rc})"
    print(f"=== {st.name}: {verdict} in {dt:.0f} s", flush=True)
    return {
        "step": st.name,
        "command": shlex.join(["python", *st.argv[1:]]),
        "rc": rc,
        "ran": rc in st.ok_codes,
        "seconds": round(dt, 1),
        "beside": st.beside,
        "out": str(st.out) if st.out else None,
        "summary": str(st.out / st.summary) if st.out and (st.out / st.summary).exists() else None,
    }


def _execute(steps: list[Step], out: Path) -> list[dict]:
    """The main sequence in order, ``beside`` steps queued on one side-lane thread.

    A step with ``joins`` (and the end of the run) waits for the side lane; a failed step stops
    the main sequence, and a failed side step stops it at the next join.
    """
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    rows: dict[int, dict] = {}
    pending: list[tuple[int, Future]] = []
    with ThreadPoolExecutor(max_workers=1) as lane:
        for i, st in enumerate(steps, 1):
            label = f"[{i}/{len(steps)}]"
            if st.beside:
                log = out / f"{st.name.replace(' ', '_').replace(':', '')}.log"
                pending.append((i, lane.submit(_run_step, st, env, label, log)))
                continue
            if st.joins and not _join(pending, rows):
                break
            rows[i] = _run_step(st, env, label)
            if not rows[i]["ran"]:
                break
        _join(pending, rows)
    return [rows[i] for i in sorted(rows)]


def _join(pending: list[tuple[int, Future]], rows: dict[int, dict]) -> bool:
    """Wait for the side lane's steps; True when every one of them ran."""
    for i, fut in pending:
        rows[i] = fut.result()
    pending.clear()
    return all(r["ran"] for r in rows.values())


def run(cfg: dict) -> dict:
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    steps = plan(cfg)
    t_all = time.perf_counter()
    results = _execute(steps, out)
    total = time.perf_counter() - t_all
    res = {
        "passed": all(r["ran"] for r in results) and len(results) == len(steps),
        "seconds": round(total, 1),
        "steps": results,
        "quick": bool(cfg["quick"]),
    }
    (out / "results.json").write_text(json.dumps(res, indent=1))
    (out / "REPORT.md").write_text(report(res, out))
    print(
        f"\nDemo {'finished' if res['passed'] else 'FAILED'} in {total / 60:.1f} min. Report: {out / 'REPORT.md'}"
    )
    check = out / "check" / "REPORT.md"
    if check.exists():
        print(f"Deployment check report: {check}")
    return res


def report(res: dict, out: Path) -> str:
    lines = [
        "# proact demo",
        "",
        f"{'All steps passed' if res['passed'] else '**A step failed**'} "
        f"in {res['seconds'] / 60:.1f} min{' (quick mode)' if res['quick'] else ''}.",
        "",
        "Steps marked *beside* ran on the second core while the main sequence went on; the "
        "total is the wall time of the whole run, not the sum of the column.",
        "",
        "| step | time (s) | result | report |",
        "| --- | ---: | --- | --- |",
    ]
    for r in res["steps"]:
        rel = os.path.relpath(r["summary"], out) if r["summary"] else ""
        verdict = "ok" if r["rc"] == 0 else "ran: verdict FAIL" if r["ran"] else "FAILED"
        name = f"{r['step']} (beside)" if r.get("beside") else r["step"]
        lines.append(f"| {name} | {r['seconds']:.0f} | {verdict} | {f'[{rel}]({rel})' if rel else ''} |")
    lines += ["", "Commands, in order:", "", "```"] + [r["command"] for r in res["steps"]] + ["```", ""]
    for r in res["steps"]:
        if r["summary"] and r["summary"].endswith(".md"):
            body = Path(r["summary"]).read_text()
            lines += [
                f"## {r['step']}",
                "",
                body.replace("](", f"]({os.path.relpath(Path(r['summary']).parent, out)}/")
                if "](" in body
                else body,
                "",
            ]
    return "\n".join(lines)


def render_clips(data: str | Path, out: str | Path) -> Path:
    """GIF + PNG strip of the exported synthdyad test clips (MP4 with their audio) and of a
    few text-motion clips titled with their caption; an index REPORT.md links them."""

    data, out = Path(data), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    lines = ["# Rendered clips", ""]
    for corpus, n in (("synthdyad", 2), ("synthdyad_text", 3)):
        ds = ClipDataset(data / corpus, "test")
        fmt = ds.motion_format
        for i in range(min(n, len(ds))):
            item = ds[i]
            cid, title = item["clip_id"], item["caption"] or item["clip_id"]
            wav = data / corpus / "export" / f"{cid}.wav"
            audio, sr = load_wav(wav) if wav.exists() else (None, None)
            video = render_motion(
                item["motion"], fmt, out / f"{cid}.mp4", audio=audio, sr=sr, title=title[:60]
            )
            strip = render_motion(item["motion"], fmt, out / f"{cid}.png", strip=True, title=title[:60])
            lines += [
                f"- `{cid}` ({corpus}): {title} -- [{video.name}]({video.name})",
                "",
                f"![{cid}]({strip.name})",
                "",
            ]
    (out / "REPORT.md").write_text("\n".join(lines))
    return out


def main(argv: list[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] == "render":
        cfg = parse_command(args[1:], "demo_render")
        print(f"rendered clips: {render_clips(cfg['data'], cfg['out']) / 'REPORT.md'}")
        return 0
    cfg = parse_command(args, "demo")
    return 0 if run(cfg)["passed"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
