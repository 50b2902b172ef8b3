"""The authors' layout end to end: a synthdyad fixture corpus written in exactly that layout
(proact.data.official.fixture) -> data_prep/prepare_official.py -> proact.train -> proact.eval
motion -> proact.runtime check, with the commands a user runs on the real download."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
HIERARCHY = REPO.parent / "shared" / "data" / "official_proact" / "hierarchy_g1.bvh"


@pytest.fixture(scope="module")
def hierarchy() -> Path:
    if not HIERARCHY.exists():
        pytest.skip(f"the authors' hierarchy is not at {HIERARCHY} (../shared/data/official_proact)")
    return HIERARCHY


def _prepare(argv: list[str]) -> dict:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "prepare_official", REPO / "data_prep" / "prepare_official.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.main(argv)


def test_fixture_corpus_is_the_authors_layout_and_loads(hierarchy, g1_mjcf, tmp_path) -> None:
    from proact.data.clips import ClipDataset, read_manifest
    from proact.data.official.g1_bvh import read_official_bvh
    from proact.data.official.layout import scan_audio_layout
    from proact.data.official.text import match_text_layout
    from proact.robot.retarget import Retargeter

    fx = write_fixture(tmp_path / "raw", hierarchy, Retargeter)
    # the files are the authors' layout, not one proact's loaders happen to accept
    assert sorted(p.name for p in (fx.audio_motion / "audio").iterdir()) == sorted(
        f"scene0{k}_audio_{s}.wav" for k in (1, 2, 3) for s in ("left", "right")
    )
    assert (
        (fx.audio_motion / "motion" / "pxb_fixed_scene01_body_pose.bvh")
        .read_text()
        .startswith(HIERARCHY.read_text().split("MOTION")[0].rstrip())
    )
    recs = json.loads((fx.seg / "text.json").read_text())
    assert {tuple(sorted(r)) for r in recs} == {
        (
            "annotation_intent",
            "annotation_structure_motion",
            "annotation_structure_pose",
            "file_name",
            "label",
        )
    }
    assert len(scan_audio_layout(fx.audio_motion)) == 3
    files, caps, skipped = match_text_layout(fx.seg)
    assert len(files) == 6 and not skipped and caps["WAVE-1"]["label"] == "WAVE"
    # retargeted within the robot's limits, with motion in it (not a rest pose)
    assert fx.retarget["limit_violations"] == 0 and fx.retarget["velocity_violations"] == 0
    for stem, q in fx.angles.items():
        assert q.shape[1] == 23 and np.ptp(q, axis=0).max() > 0.05, stem

    am = _prepare([f"src={fx.audio_motion}", f"out={tmp_path / 'official_audio'}"])
    tx = _prepare([f"src={fx.seg}", f"out={tmp_path / 'official_text'}"])
    assert {s: v["n_clips"] for s, v in am["splits"].items()} == {"train": 1, "val": 1, "test": 1}
    assert {s: v["n_clips"] for s, v in tx["splits"].items()} == {"train": 2, "val": 2, "test": 2}
    ds = ClipDataset(tmp_path / "official_audio", "train")
    first = read_manifest(tmp_path / "official_audio")["clips"][0]
    # the loader returns the angles the writer was given (6-decimal degrees in the file)
    np.testing.assert_allclose(
        ds[0]["motion"][:, :23], fx.angles[first["meta"]["recording"]][:150], atol=1e-6
    )
    assert first["meta"]["sample_rate"] == 16000 and set(first["meta"]["state"]) == {0}
    np.testing.assert_allclose(
        read_official_bvh(fx.seg / "bvh" / "CLAP-3.bvh").angles, fx.angles["CLAP-3"], atol=1e-6
    )
    test_caps = {c["captions"][0] for c in tx["clips"] if c["split"] == "test"}
    train_caps = {c["captions"][0] for c in tx["clips"] if c["split"] == "train"}
    assert test_caps and not test_caps & train_caps  # the test take carries the held-out wording


def write_fixture(root: Path, hierarchy: Path, retargeter, **kw):
    from proact.data.official.fixture import write_fixture_corpus

    kw.setdefault("seconds", 5.0)
    kw.setdefault("labels", ("wave", "clap"))
    return write_fixture_corpus(root, hierarchy, retargeter, **kw)


def _run(args: list[str], cwd: Path, timings: dict, name: str) -> str:
    env = dict(
        os.environ, HF_HUB_OFFLINE="1", TRANSFORMERS_OFFLINE="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl")
    )
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900)
    timings[name] = round(time.perf_counter() - t0, 1)
    assert r.returncode == 0, (
        f"{' '.join(args)} failed ({r.returncode}):\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    )
    return r.stdout


# Steps of the end-to-end models. The deployment check's motion figures fail on the 4-step
# fast_dev models (targets out of range, acceleration violations, tracking RMSE 0.65 rad), as
# on the quick demo's, and at 1500 / 300 steps on 1 self-contact frame (right hand on the
# pelvis, -3.3 mm). 3000 / 300 steps passed every figure with the default thresholds and no
# waiver (experiments/table2_motion/README.md): that is what the test runs.
BACKBONE_STEPS = 3000
CONTROLNET_STEPS = 300
SHRINK = ["shrink.overrides.width=64", "shrink.overrides.depth=2", "shrink.overrides.heads=4"]


@pytest.mark.slow
def test_official_layout_trains_evaluates_and_passes_the_deployment_check(
    hierarchy, g1_mjcf, tmp_path
) -> None:
    from proact.robot.retarget import Retargeter

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    fx = write_fixture(
        tmp_path / "raw",
        hierarchy,
        Retargeter,
        seconds=30.0,
        labels=("wave", "clap", "point_forward", "shrug"),
    )
    timings["fixture"] = round(time.perf_counter() - t0, 1)
    data, runs = tmp_path / "data", tmp_path / "outputs"
    py = REPO / "data_prep" / "prepare_official.py"
    _run(
        [str(py), f"src={fx.audio_motion}", f"out={data / 'official_audio'}"], REPO, timings, "prepare_audio"
    )
    _run([str(py), f"src={fx.seg}", f"out={data / 'official_text'}"], REPO, timings, "prepare_text")
    common = ["debug=fast_dev", f"paths.data_dir={data}", *SHRINK]
    bb, cn = runs / "backbone", runs / "controlnet"
    _run(
        [
            "-m",
            "proact.train",
            "data=official_audio",
            *common,
            f"trainer.max_steps={BACKBONE_STEPS}",
            "trainer.val_check_interval=500",
            f"hydra.run.dir={bb}",
        ],
        REPO,
        timings,
        "train_backbone",
    )
    _run(
        [
            "-m",
            "proact.train",
            "stage=controlnet",
            "data=official_text",
            *common,
            f"backbone_ckpt={bb / 'model.pt'}",
            f"trainer.max_steps={CONTROLNET_STEPS}",
            "trainer.val_check_interval=100",
            f"hydra.run.dir={cn}",
        ],
        REPO,
        timings,
        "train_controlnet",
    )
    cfg = json.loads(json.dumps(__import__("yaml").safe_load((cn / "config.yaml").read_text())))
    assert cfg["data"]["root"].endswith("official_text")  # the command line's data= replaced the stage's
    _run(
        [
            "-m",
            "proact.train",
            "stage=fgd_ae",
            "data=official_audio",
            *common,
            f"hydra.run.dir={runs / 'fgd_ae'}",
        ],
        REPO,
        timings,
        "train_fgd_ae",
    )
    _run(
        [
            "-m",
            "proact.train",
            "stage=retrieval",
            "data=official_text",
            *common,
            f"hydra.run.dir={runs / 'retrieval'}",
        ],
        REPO,
        timings,
        "train_retrieval",
    )
    ev = runs / "eval_motion_official"
    _run(
        [
            "-m",
            "proact.eval",
            "motion",
            f"ckpt={bb / 'model.pt'}",
            f"controlnet={cn / 'model.pt'}",
            f"fgd_ae={runs / 'fgd_ae' / 'model.pt'}",
            f"retrieval={runs / 'retrieval' / 'model.pt'}",
            f"data={data / 'official_audio'}",
            f"text_data={data / 'official_text'}",
            "seeds=1",
            "progress=false",
            f"out={ev}",
        ],
        REPO,
        timings,
        "eval_motion",
    )
    res = json.loads((ev / "results.json").read_text())
    gt, ours = res["systems"]["gt"]["audio"], res["systems"]["backbone"]["audio"]
    # a G1 corpus gets the skeleton metrics through MJCF FK: BeatAlign and Div_kin are numbers
    assert np.isfinite(gt["beat_align"]["mean"]) and gt["div_kinetic"]["mean"] > 0
    assert np.isfinite(ours["fgd"]["mean"]) and np.isfinite(ours["beat_align"]["mean"])
    assert "controlnet" in res["systems"] and res["text"]
    ck = runs / "check"
    out = _run(
        [
            "-m",
            "proact.runtime",
            "check",
            "session=synth:60",
            "budget_s=1.0",
            "render=false",
            f"ckpt={bb / 'model.pt'}",
            f"controlnet={cn / 'model.pt'}",
            f"out={ck}",
        ],
        REPO,
        timings,
        "check",
    )
    rep = json.loads((ck / "results.json").read_text())
    assert not rep["waived"] and rep["thresholds"] == _default_thresholds()  # nothing loosened
    ex = rep["exercised"]
    assert ex["gesture_intents_executed"] >= 1 and ex["locomotion_executed"] >= 1
    timings["total"] = round(time.perf_counter() - t0, 1)
    print("official e2e timings (s):", json.dumps(timings))
    failed = {c["id"]: c["value"] for c in rep["checks"] if not c["passed"]}
    assert rep["passed"] and "deployment check PASSED" in out, failed


def _default_thresholds() -> dict:
    from dataclasses import asdict

    from proact.runtime.check import Thresholds

    return asdict(Thresholds())
