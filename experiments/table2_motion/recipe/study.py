"""The backbone-recipe study of issue 29: train recipe variants, score them with Table 2.

    .venv/bin/python experiments/table2_motion/recipe/study.py run variants=[old,ema] steps=600 \\
        train_seeds=[0] data=<data dir> fgd_ae=<fgd_ae model.pt> out=<study folder>
    .venv/bin/python experiments/table2_motion/recipe/study.py table out=<study folder> \\
        dest=experiments/table2_motion/recipe

``run``: for every (variant, training seed) one ``python -m proact.train`` (stage backbone,
the variant's overrides from ``variants.yaml``, ``snapshots=`` extra model.pt exports along
the run) and one ``python -m proact.eval motion`` per exported model on the corpus' test
split (backbone only, the retrieval / random-train baselines and the paired bootstrap).
Compute is the training process' CPU-seconds (user + system of the child, from
``resource.getrusage``), so it reads the same on a loaded and an idle machine. Each finished
evaluation appends one row to ``<out>/runs.jsonl``; a row already there is not redone.

``table``: the ablation table (mean +- std over training seeds of each seed's mean over
sampling seeds) as ``ablation.md`` / ``ablation.json``, and the scaling curve (speed corr.
and stress BeatAlign against training steps, every variant on the same axes) as
``scaling.json`` / ``scaling.png``.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[3]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from proact.cli import parse_overrides, run_cli  # noqa: E402
from proact.errors import ConfigError  # noqa: E402

HERE = Path(__file__).resolve().parent
METRICS = ("speed_corr", "beat_align_stress", "beat_align", "fgd")
# paired per-clip differences read from the eval's significance table (row - backbone)
VS = ("nn_retrieval", "random_train", "backbone_wrong_audio")


def load_variants(path: str | Path) -> dict[str, list[str]]:
    """``variants.yaml``: name -> flat list of overrides (YAML anchors may nest lists)."""
    import yaml

    raw = yaml.safe_load(Path(path).read_text())

    def flat(x: Any) -> list[str]:
        return [s for v in x for s in flat(v)] if isinstance(x, list) else [str(x)]

    return {k: flat(v) for k, v in raw.items()}


def train_run(
    run_dir: Path, overrides: list[str], steps: int, seed: int, snapshots: list[int], data: str
) -> dict[str, Any]:
    """One training subprocess; returns its wall and CPU seconds (children's rusage delta)."""
    argv = [
        sys.executable,
        "-m",
        "proact.train",
        f"paths.data_dir={data}",
        f"hydra.run.dir={run_dir}",
        f"seed={seed}",
        f"trainer.max_steps={steps}",
        "trainer.enable_progress_bar=false",
        "callbacks.progress_bar=null",
        "callbacks.render_samples=null",
        f"callbacks.snapshot_exports.steps=[{','.join(str(s) for s in snapshots if s < steps)}]",
        *overrides,
    ]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    with open(run_dir.parent / f"{run_dir.name}.log", "w") as log:
        rc = subprocess.call(argv, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if rc != 0:
        raise ConfigError(
            f"training {run_dir} failed (exit {rc}); see {run_dir.parent / (run_dir.name + '.log')}"
        )
    fit = json.loads((run_dir / "results.json").read_text()).get("fit_seconds")
    return {
        "wall_s": round(time.perf_counter() - t0, 1),
        "fit_wall_s": fit,
        "cpu_s": round(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime, 1),
    }


def eval_model(model: Path, out: Path, cfg: dict[str, Any]) -> dict[str, Any]:
    """Table 2 of one backbone model.pt: the figures the study compares (``eval_overrides``
    appended to the eval's command line, e.g. its sampling: ``audio_guidance=1``)."""
    argv = [
        sys.executable,
        "-m",
        "proact.eval",
        "motion",
        f"ckpt={model}",
        f"fgd_ae={cfg['fgd_ae']}",
        f"data={cfg['data']}/synthdyad",
        f"seeds={cfg['eval_seeds']}",
        f"out={out}",
        "plot=false",
        "progress=false",
        "n_samples=0",
        *[str(o) for o in cfg.get("eval_overrides") or []],
    ]
    with open(out.parent / f"{out.name}.log", "w") as log:
        rc = subprocess.call(argv, stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    if rc != 0:
        raise ConfigError(f"evaluation of {model} failed (exit {rc}); see {out.parent / (out.name + '.log')}")
    return summarise_eval(json.loads((out / "results.json").read_text()))


def summarise_eval(res: dict[str, Any]) -> dict[str, Any]:
    """The study's figures of one eval-motion results.json (means over its sampling seeds)."""
    sysm = res["systems"]
    row: dict[str, Any] = {"test_clips": res["corpus"]["test_clips"], "eval_wall_s": res.get("wall_s")}
    for name in ("backbone", "nn_retrieval", "random_train", "gt", "backbone_wrong_audio"):
        audio = sysm.get(name, {}).get("audio", {})
        row[name] = {m: audio[m]["mean"] for m in METRICS if m in audio}
        if name == "backbone":
            row["backbone_seed_std"] = {m: audio[m]["std"] for m in METRICS if m in audio}
    for name in VS:
        sig = res.get("significance", {}).get(name, {})
        row[f"vs_{name}"] = {m: {k: sig[m].get(k) for k in ("diff", "lo", "hi", "separated")} for m in sig}
    return row


def trained(
    run_dir: Path, overrides: list[str], steps: int, seed: int, snapshots: list[int], data: str
) -> dict[str, Any]:
    """The run's compute, training it first unless an earlier call did (``compute.json``): a
    second ``tag`` (another eval sampling) of the same variant scores the same weights."""
    done = run_dir / "compute.json"
    if done.exists() and (run_dir / "model.pt").exists():
        return json.loads(done.read_text())
    compute = train_run(run_dir, overrides, steps, seed, snapshots, data)
    done.write_text(json.dumps(compute))
    return compute


def corpus_clips(data: str) -> int:
    """The number of clips the synthdyad corpus under ``data`` was generated with (train + val + test)."""
    manifest = Path(data) / "synthdyad" / "manifest.json"
    if not manifest.exists():
        raise ConfigError(f"{manifest}: no synthdyad corpus under {data}")
    return int(json.loads(manifest.read_text())["config"]["n_clips"])


def done_keys(path: Path) -> set[tuple[str, int, int]]:
    if not path.exists():
        return set()
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return {(r["variant"], r["train_seed"], r["step"]) for r in rows}


def run_study(cfg: dict[str, Any]) -> Path:
    """Train and score every (variant, training seed); rows appended to runs.jsonl."""
    if not cfg["data"] or not cfg["fgd_ae"] or not cfg["out"]:
        raise ConfigError("run needs data=<data dir>, fgd_ae=<FGD autoencoder model.pt> and out=<folder>")
    variants = load_variants(REPO / cfg["variants_file"])
    unknown = [v for v in cfg["variants"] if v not in variants]
    if unknown:
        raise ConfigError(f"variants {unknown} are not in {cfg['variants_file']} ({sorted(variants)})")
    out = Path(cfg["out"])
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "runs.jsonl"
    steps = int(cfg["steps"])
    tag = str(cfg.get("tag") or "")
    train_data = str(cfg.get("train_data") or cfg["data"])
    train_clips = corpus_clips(train_data)
    for name in cfg["variants"]:
        for seed in [int(s) for s in cfg["train_seeds"]]:
            points = sorted({*(int(s) for s in cfg["snapshots"] if int(s) < steps), steps})
            if all((name + tag, seed, p) in done_keys(rows_path) for p in points):
                continue
            # a run trained on another corpus than the one scoring it has its own folder
            other = f"_train{train_clips}" if train_data != str(cfg["data"]) else ""
            run_dir = out / f"{name}_s{seed}_n{steps}{other}"
            compute = trained(run_dir, variants[name], steps, seed, points[:-1], train_data)
            for p in points:
                model = (
                    run_dir / "model.pt" if p == steps else run_dir / "snapshots" / f"model_step{p:07d}.pt"
                )
                row = eval_model(model, run_dir / f"eval{tag}_step{p}", cfg)
                row.update(
                    variant=name + tag,
                    train_seed=seed,
                    step=p,
                    run_steps=steps,
                    overrides=variants[name],
                    eval_overrides=list(cfg.get("eval_overrides") or []),
                    train_corpus_clips=train_clips,
                    compute=compute if p == steps else None,
                )
                with open(rows_path, "a") as f:
                    f.write(json.dumps(row) + "\n")
                print(
                    json.dumps({k: row[k] for k in ("variant", "train_seed", "step", "backbone")}), flush=True
                )
    return rows_path


def main(argv: list[str] | None = None) -> Any:
    args = list(sys.argv[1:] if argv is None else argv)
    cmd = args.pop(0) if args and "=" not in args[0] else "run"
    import yaml

    cfg = parse_overrides(args, yaml.safe_load((HERE / "study.yaml").read_text()))
    if cmd == "run":
        return str(run_study(cfg))
    if cmd == "table":
        from table import write_tables  # the sibling module (this folder is on sys.path as the script's)

        return write_tables(Path(cfg["out"]), REPO / cfg["dest"])
    raise ConfigError(f"unknown command {cmd!r}: run | table")


if __name__ == "__main__":
    run_cli(main)
