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
    stats = {
        "motion_mean": mean,
        "motion_std": np.full(fmt.dim, 0.02, np.float32),
        "audio_mean": np.zeros(362, np.float32),
        "audio_std": np.ones(362, np.float32),
    }
    if controlnet:
        net = build_controlnet(base, text_dim=384)
        cfg = {
            "stage": "controlnet",
            "preset": "tiny",
            "text_encoder": {"name": "minilm"},
            "net": {"_target_": "proact.training.nets.build_controlnet", "base": base, "text_dim": 384},
        }
    else:
        net = build_dit(**base)
        cfg = {
            "stage": "backbone",
            "preset": "tiny",
            "net": {"_target_": "proact.training.nets.build_dit", **base},
        }
    save_export(path, make_export(net.state_dict(), cfg, fmt.to_dict(), stats))
    return str(path)


@pytest.mark.timeout(600)
def test_record_study_writes_videos_and_sheets(tmp_path) -> None:
    from proact.analysis.ratings import load_likert, load_pairwise
    from proact.runtime.session import synthesize_session
    from proact.runtime.study import record_study

    bb = export_tiny_human(tmp_path / "bb.pt")
    cn = export_tiny_human(tmp_path / "cn.pt", controlnet=True)
    res = record_study(
        synthesize_session(4.0, seed=0),
        bb,
        cn,
        tmp_path / "study",
        configs=["speech_only", "motion", "full"],
        steps=2,
    )
    for name in ("speech_only", "motion", "full"):
        assert (tmp_path / "study" / f"{name}.mp4").stat().st_size > 1000
    still = np.load(tmp_path / "study" / "speech_only.npy")
    moving = np.load(tmp_path / "study" / "motion.npy")
    assert np.ptp(still, axis=0).max() == 0 and np.ptp(moving, axis=0).max() > 0
    assert (
        json.loads((tmp_path / "study" / "results.json").read_text())["configs"].keys()
        == res["configs"].keys()
    )
    # fill the blank sheets as raters would and read them back through the analysis
    for sheet, loader, score in (
        ("observer_pairwise_sheet.csv", load_pairwise, lambda i: i % 3 - 1),
        ("participant_likert_sheet.csv", load_likert, lambda i: 4 + i % 2),
    ):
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


@pytest.mark.timeout(600)
def test_settings_c_and_d_plan_over_real_http_and_the_stand_in_is_flagged(tmp_path, monkeypatch) -> None:
    """c) is the planner without the Context Encoder, d) the full system: through the loopback
    OpenAI-compatible server (real HTTP), c sends no memory-bank requests and d does; without
    a model both fall back to the heuristic and results.json says so."""
    from proact.cognitive.llm.loopback import LLMTestServer
    from proact.runtime.session import synthesize_session
    from proact.runtime.study import record_study

    monkeypatch.setenv("PROACT_TEST_KEY", "x")
    bb = export_tiny_human(tmp_path / "bb.pt")
    cn = export_tiny_human(tmp_path / "cn.pt", controlnet=True)
    names = {}
    for cfg in ("planner", "full"):
        with LLMTestServer() as srv:
            res = record_study(
                synthesize_session(6.0, seed=0),
                bb,
                cn,
                tmp_path / cfg,
                configs=[cfg],
                steps=2,
                llm={"model": "m", "base_url": srv.url, "api_key_env": "PROACT_TEST_KEY"},
                render=False,
            )
            names[cfg] = {srv.schema_name(r["body"]) for r in srv.requests}
        c = res["configs"][cfg]
        assert (
            c["cognitive"] == {"planner": "no_encoder", "full": "full"}[cfg] and not c["cognitive_stand_in"]
        )
        assert c["setting"] == {"planner": "c", "full": "d"}[cfg] and not res["cognitive_stand_in"]
    assert names["planner"] and names["full"]
    assert not any("memory" in n for n in names["planner"]) and any("memory" in n for n in names["full"])
    res = record_study(
        synthesize_session(4.0, seed=0),
        bb,
        cn,
        tmp_path / "none",
        configs=["motion", "full"],
        steps=2,
        render=False,
    )
    assert res["cognitive_stand_in"] and res["configs"]["full"]["cognitive"] == "heuristic"
    assert (
        res["configs"]["motion"]["cognitive"] is None and not res["configs"]["motion"]["cognitive_stand_in"]
    )
    assert json.loads((tmp_path / "none" / "results.json").read_text())["cognitive_stand_in"] is True
