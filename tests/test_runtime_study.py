"""Study recordings: each configuration becomes a video with audio and the sheets import."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest


def export_tiny_human(path, controlnet: bool = False) -> str:
    import torch

    from proact.motion.representation import MotionFormat
    from proact.motion.skeleton import synthetic_skeleton
    from proact.training.checkpoint import make_export, save_export
    from proact.training.nets import build_controlnet, build_dit

    fmt = MotionFormat(synthetic_skeleton(), "synthdyad")
    torch.manual_seed(0)
    base = {"preset": "tiny", "motion_dim": fmt.dim, "audio_dim": 362, "overrides": {}}
    mean = np.zeros(fmt.dim, np.float32)
    mean[fmt.root_pos_slice] = [0.0, 0.95, 0.0]
    stats = {"motion_mean": mean, "motion_std": np.full(fmt.dim, 0.02, np.float32),
             "audio_mean": np.zeros(362, np.float32), "audio_std": np.ones(362, np.float32)}
    if controlnet:
        net = build_controlnet(base, text_dim=384)
        cfg = {"stage": "controlnet", "preset": "tiny", "text_encoder": {"name": "minilm"},
               "net": {"_target_": "proact.training.nets.build_controlnet", "base": base, "text_dim": 384}}
    else:
        net = build_dit(**base)
        cfg = {"stage": "backbone", "preset": "tiny", "net": {"_target_": "proact.training.nets.build_dit", **base}}
    save_export(path, make_export(net.state_dict(), cfg, fmt.to_dict(), stats))
    return str(path)


@pytest.mark.timeout(600)
def test_record_study_writes_videos_and_sheets(tmp_path) -> None:
    from proact.analysis.ratings import load_likert, load_pairwise
    from proact.runtime.session import synthesize_session
    from proact.runtime.study import record_study

    bb = export_tiny_human(tmp_path / "bb.pt")
    cn = export_tiny_human(tmp_path / "cn.pt", controlnet=True)
    res = record_study(synthesize_session(4.0, seed=0), bb, cn, tmp_path / "study",
                       configs=["speech_only", "motion", "full"], steps=2)
    for name in ("speech_only", "motion", "full"):
        assert (tmp_path / "study" / f"{name}.mp4").stat().st_size > 1000
    still = np.load(tmp_path / "study" / "speech_only.npy")
    moving = np.load(tmp_path / "study" / "motion.npy")
    assert np.ptp(still, axis=0).max() == 0 and np.ptp(moving, axis=0).max() > 0
    assert json.loads((tmp_path / "study" / "results.json").read_text())["configs"].keys() == res["configs"].keys()
    # fill the blank sheets as raters would and read them back through the analysis
    for sheet, loader, score in (("observer_pairwise_sheet.csv", load_pairwise, lambda i: i % 3 - 1),
                                 ("participant_likert_sheet.csv", load_likert, lambda i: 4 + i % 2)):
        rows = list(csv.DictReader((tmp_path / "study" / sheet).open()))
        who = "observer" if "observer" in sheet else "participant"
        for i, r in enumerate(rows):
            r[who], r["score"] = "rater1", str(score(i))
        filled = tmp_path / f"filled_{sheet}"
        with filled.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        assert loader(filled)
