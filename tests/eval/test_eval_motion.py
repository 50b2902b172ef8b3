"""`python -m proact.eval motion` end to end on small real corpora and tiny models.

The audio-motion corpus is a small real synthdyad build (so its stresses and onsets are the
real ones); the text corpus is the tiny captioned fixture. Models are randomly initialised
exports in the real ``model.pt`` format (loaded through the same code as trained ones); the
metric checks that need structure (GT vs wrong audio, mean pose) do not depend on them.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from proact.errors import CheckpointError, ConfigError, DataError
from proact.eval import motion as em


def _export(path: Path, net: torch.nn.Module, config: dict, root: Path) -> Path:
    from proact.data.clips import load_stats, read_manifest
    from proact.training.checkpoint import make_export, save_export

    man = read_manifest(root)
    return save_export(
        path,
        make_export(net.state_dict(), config, man["motion_format"], load_stats(root), {"global_step": 0}),
    )


def make_models(root: Path, audio: Path, text: Path) -> dict[str, Path]:
    """Randomly initialised tiny exports of every checkpoint kind the evaluation takes."""
    from proact.eval.feature_extractor import build_ae
    from proact.eval.retrieval import build_retrieval
    from proact.training.nets import build_controlnet, build_dit

    d = 78
    torch.manual_seed(0)
    dit_args = {
        "preset": "tiny",
        "motion_dim": d,
        "audio_dim": 362,
        "overrides": {"width": 32, "depth": 1, "heads": 2, "mlp_ratio": 2.0},
    }
    base = build_dit(**dit_args)
    te = {"_target_": "proact.motion.text.build_text_encoder", "name": "minilm"}
    ck = {
        "backbone": _export(
            root / "backbone.pt",
            base,
            {
                "stage": "backbone",
                "preset": "tiny",
                "net": {"_target_": "proact.training.nets.build_dit", **dit_args},
            },
            audio,
        ),
        "diffusion": _export(
            root / "diffusion.pt",
            build_dit(**dit_args),
            {
                "stage": "diffusion",
                "preset": "tiny",
                "net": {"_target_": "proact.training.nets.build_dit", **dit_args},
                "diffusion": {"num_timesteps": 1000, "schedule": "cosine"},
            },
            audio,
        ),
    }
    cn = build_controlnet(dit_args, 384)
    cn.base.load_state_dict(base.state_dict())  # a ControlNet on this very backbone
    cn_net = {"_target_": "proact.training.nets.build_controlnet", "base": dit_args, "text_dim": 384}
    # exported with the audio corpus' stats, i.e. the normalisation its frozen base was trained in
    ck["controlnet"] = _export(
        root / "controlnet.pt",
        cn,
        {"stage": "controlnet", "preset": "tiny", "net": cn_net, "text_encoder": te},
        audio,
    )
    ck["joint"] = _export(
        root / "joint.pt",
        build_controlnet(dit_args, 384, options={"freeze_base": False}),
        {
            "stage": "joint",
            "preset": "tiny",
            "text_encoder": te,
            "net": {**cn_net, "options": {"freeze_base": False}},
        },
        audio,
    )
    ae_args = {"preset": "tiny", "motion_dim": d, "window": 60}
    ck["fgd_ae"] = _export(
        root / "fgd_ae.pt",
        build_ae(**ae_args),
        {"stage": "fgd_ae", "net": {"_target_": "proact.eval.feature_extractor.build_ae", **ae_args}},
        audio,
    )
    r_args = {"preset": "tiny", "motion_dim": d, "text_dim": 384}
    ck["retrieval"] = _export(
        root / "retrieval.pt",
        build_retrieval(**r_args),
        {
            "stage": "retrieval",
            "text_encoder": te,
            "net": {"_target_": "proact.eval.retrieval.build_retrieval", **r_args},
        },
        text,
    )
    return ck


@pytest.fixture(scope="module")
def setup(tmp_path_factory) -> dict:
    from proact.data.synthdyad import build_synthdyad
    from proact.training.fixtures import write_tiny_corpus

    root = tmp_path_factory.mktemp("evalmotion")
    audio = root / "synthdyad"
    build_synthdyad(audio, seed=0, n_clips=18, n_export=0, progress=False)  # 3 sessions: 6 test clips
    text = write_tiny_corpus(root / "synthdyad_text", "text", n_train=6, n_val=2, n_test=6, seed=1)
    return {"root": root, "audio": audio, "text": text, "ck": make_models(root, audio, text)}


def _argv(s: dict, out: Path, **over) -> list[str]:
    ck = s["ck"]
    args = {
        "ckpt": ck["backbone"],
        "controlnet": ck["controlnet"],
        "joint": ck["joint"],
        "diffusion": ck["diffusion"],
        "fgd_ae": ck["fgd_ae"],
        "retrieval": ck["retrieval"],
        "data": s["audio"],
        "text_data": s["text"],
        "seeds": 2,
        "steps": 2,
        "ddim_steps": 2,
        "out": out,
        "progress": False,
        **over,
    }
    return [f"{k}={v}" for k, v in args.items() if v is not None]


def test_cli_end_to_end_writes_table_json_plot(setup, tmp_path, capsys):
    from proact.eval.__main__ import main

    out = tmp_path / "eval"
    assert main(["motion", *_argv(setup, out, guidance=2.0, guidance_until=0.5)]) == 0
    res = json.loads((out / "results.json").read_text())
    sy = res["systems"]
    assert set(sy) >= {
        "gt",
        "backbone",
        "controlnet",
        "controlnet_guided",
        "joint",
        "diffusion",
        "mean_pose",
        "gt_wrong_audio",
        "backbone_wrong_audio",
    }
    # the guided ControlNet is a text-control row of its own (same checkpoint, other motion)
    assert (
        not sy["controlnet_guided"]["audio"]
        and 0.0 <= sy["controlnet_guided"]["text"]["gesture_acc"]["mean"] <= 1
    )
    assert "Ours (ControlNet, guided)" in (out / "REPORT.md").read_text()
    bb = sy["backbone"]["audio"]
    assert len(bb["fgd"]["per_seed"]) == 2 and bb["fgd"]["mean"] > 0
    assert bb["div_k"]["std"] is not None and res["corpus"]["test_clips"] == 6
    # no intention: the ControlNet's stream is the backbone's (checked, not assumed)
    assert max(res["checks"]["controlnet_no_intention_max_abs_diff"]) == 0.0
    assert sy["controlnet"]["audio"]["beat_align"] == bb["beat_align"]
    # text metrics for the controllable systems, BERTScore honestly absent
    for k in ("gt", "controlnet", "joint", "backbone"):
        t = sy[k]["text"]
        assert 0.0 <= t["top1"]["mean"] <= t["top3"]["mean"] <= 1.0 and t["mm_dist"]["mean"] > 0
        assert 0.0 <= t["gesture_acc"]["mean"] <= 1.0
        assert t["speed_ratio"]["mean"] > 0 and t["accel_ratio"]["mean"] > 0
    # the motion-energy ratios divide by the GT clips' own: exactly 1 for the GT row
    assert sy["gt"]["text"]["speed_ratio"]["mean"] == pytest.approx(1.0)
    assert sy["gt"]["text"]["accel_ratio"]["mean"] == pytest.approx(1.0)
    # ... and not for a generated row (a ratio of a motion to itself would read 1 everywhere)
    assert abs(sy["controlnet"]["text"]["accel_ratio"]["mean"] - 1.0) > 1e-3
    assert res["text"]["bertscore"] == {"measured": False, "reason": em.NOT_MEASURED_VLM}
    assert res["text"]["held_out_caption_fraction"] == 0.0  # the tiny fixture reuses its train captions
    tp = res["text"]["text_probe"]
    assert tp["encoder"] == "minilm" and 0.0 <= tp["accuracy"] <= 1.0 and tp["n_test_captions"] == 2 * 6
    assert res["machine"]["usable_cores"] >= 1 and res["config"]["seeds"] == 2
    report = (out / "REPORT.md").read_text()
    # every BeatAlign column names its variant; diversity is "closer to GT", not "higher is better"
    assert (
        "| System | FGD ↓ | BeatAlign ↑ [proact] | BeatAlign ↑ [fact] | BeatAlign ↑ [bailando] "
        "| BeatAlign ↑ [emage_bc] | Div_k → GT | BERTScore ↑"
    ) in report
    assert "Paired per-clip differences vs the backbone" in report and "(N 24, d 8, floor" in report
    assert "Every clip counts: 6 clips scored in every row" in report
    assert set(sy) >= {"nn_retrieval", "random_train"} and res["baselines"]["measured"]
    assert res["protocol"]["beat_align_variants"]["fact"].startswith("FACT/AIST++")
    for k in ("gt", "backbone", "mean_pose", "nn_retrieval"):
        a = sy[k]["audio"]
        assert a["beat_align_variant"] == "proact" and a["clips_scored"] == 6
        assert all(
            0.0 <= a[f"beat_align_{v}"]["mean"] <= 1.0 for v in ("proact", "fact", "bailando", "emage_bc")
        )
    sig = res["significance"]["nn_retrieval"]["beat_align_fact"]
    # 6 test clips < bootstrap_min_clips (10): intervals given, nothing marked separated
    assert (
        sig["lo"] <= sig["diff"] <= sig["hi"] and sig["separated"] is False and "6 clips < 10" in sig["note"]
    )
    assert "6 test clips < 10: nothing is marked separated" in report
    # the stress BeatAlign is paired per clip too, when every clip has its stresses (this corpus' do)
    st = res["significance"]["nn_retrieval"]["beat_align_stress"]
    assert st["n"] == 6 and st["lo"] <= st["diff"] <= st["hi"]
    assert "| BeatAlign vs stresses | Speed corr. |" in report
    # what each generator ran with, read from the generator (this fixture's backbone has no sampling)
    assert res["checkpoints"]["ckpt"]["audio_guidance"] == {
        "audio_guidance": 1.0,
        "audio_guidance_until": 1.0,
        "seam_blend": 0,
    }
    assert "audio guidance" not in report.split("Checkpoints:")[1]
    assert "seam blend" not in report.split("Checkpoints:")[1]
    assert (
        sy["backbone"]["audio"]["fgd_trust"]["latent_dim"] == 8
        and sy["backbone"]["audio"]["fgd_trust"]["warning"]
    )
    assert em.NOT_MEASURED_VLM in report and "Ours (ControlNet)" in report and "R@1" in report
    assert "Text-only reference" in report
    # 6 text clips < 32: every R-precision row says it is not the T2M protocol
    assert "Ours (ControlNet) [not the T2M protocol]" in report and res["text"][
        "r_precision_protocol"
    ].startswith("not")
    png = (out / "metrics.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    with np.load(out / "samples.npz") as z:
        assert z["gt"].shape[1:] == (150, 78) and z["backbone"].shape == z["gt"].shape
    assert "Table 2 protocol" in capsys.readouterr().out


def _all_splits(root: Path) -> em.Corpus:
    parts = [em.load_corpus(root, "data")]
    from proact.data.clips import ClipDataset

    for split in ("train", "val"):
        ds = ClipDataset(root, split)
        parts.append(
            em.Corpus(
                root,
                ds.manifest,
                ds.motion,
                ds.audio_agent,
                ds.audio_user,
                ds.clips,
                parts[0].stats,
                parts[0].fmt,
            )
        )
    p0 = parts[0]
    return em.Corpus(
        root,
        p0.manifest,
        *(np.concatenate([getattr(p, k) for p in parts]) for k in ("motion", "audio_agent", "audio_user")),
        [c for p in parts for c in p.clips],
        p0.stats,
        p0.fmt,
    )


def test_gt_beats_align_better_than_wrong_audio_and_mean_pose_is_still(setup):
    """Constructed checks on real synthdyad clips (all 18 clips of the fixture; no model involved)."""
    corpus = _all_splits(setup["audio"])
    assert corpus.n == 18
    scorer = em.AudioScorer(corpus, None, dict(em.DEFAULTS))
    own = scorer.score(corpus.motion)
    wrong = scorer.score(corpus.motion, wrong=True)
    assert own["beat_align"] > wrong["beat_align"] + 0.1, (own["beat_align"], wrong["beat_align"])
    assert own["beat_align_stress"] > wrong["beat_align_stress"] + 0.2
    assert own["speed_corr"] == pytest.approx(1.0) and abs(wrong["speed_corr"]) < 0.3
    # the onset picker finds the agent's stressed syllables in its features
    hits = [
        np.abs(scorer.audio_beats[i][:, None] - np.asarray(c["meta"]["stresses_agent"])[None]).min(0)
        for i, c in enumerate(corpus.clips)
        if c["meta"]["stresses_agent"] and scorer.audio_beats[i].size
    ]
    assert np.median(np.concatenate(hits)) < 0.07
    mean_pose = np.broadcast_to(corpus.stats["motion_mean"], corpus.motion.shape)
    mp = scorer.score(mean_pose)
    assert abs(mp["div_k"]) < 1e-20
    # every clip counts: a still clip scores 0 under every variant (it used to be NaN and dropped)
    assert mp["clips_without_motion_beats"] == corpus.n and mp["beat_align"] == 0.0
    for v in ("proact", "fact", "bailando", "emage_bc"):
        assert mp[f"beat_align_{v}"] == 0.0 and mp[f"clips_without_motion_beats_{v}"] == corpus.n
    assert mp["beat_align_audio_side"] == 0.0
    assert scorer.score(corpus.motion)["div_k"] > 1e-4


def test_recaption_path_gives_a_bertscore(setup, tmp_path):
    pytest.importorskip("bert_score")
    from tests.llm_server import LLMTestServer

    def responder(body: dict) -> dict:
        n_images = sum(1 for p in body["messages"][0]["content"] if p.get("type") == "image_url")
        return {"caption": f"The person raises a hand and waves it ({n_images} frames)."}

    out = tmp_path / "eval"
    ck = setup["ck"]
    with LLMTestServer(responder=responder) as srv:
        cfg = dict(
            em.DEFAULTS,
            ckpt=ck["backbone"],
            controlnet=ck["controlnet"],
            fgd_ae=ck["fgd_ae"],
            retrieval=ck["retrieval"],
            data=setup["audio"],
            text_data=setup["text"],
            seeds=1,
            steps=2,
            max_clips=2,
            out=out,
            progress=False,
            plot=False,
        )
        cfg.update(
            {"recaption.base_url": srv.url, "recaption.model": "loopback-vlm", "recaption.n_frames": 3}
        )
        res = em.evaluate(cfg)
        n_requests = len(srv.requests)
    bs = res["systems"]["controlnet"]["text"]["bertscore"]["mean"]
    assert 0.0 < bs <= 1.0
    assert res["text"]["bertscore"]["measured"] and res["text"]["bertscore"]["calls"] == n_requests > 0
    assert res["systems"]["gt"]["text"]["recaptions_seed0"][0].startswith("The person raises")
    assert "not measured" not in (out / "REPORT.md").read_text().split("## Text")[0]
    assert len((out / "recaption_cache.jsonl").read_text().splitlines()) >= 1
    # cached: a second run against a dead server asks nothing and scores the same
    res2 = em.evaluate(cfg)
    assert res2["text"]["bertscore"]["calls"] == 0
    assert res2["systems"]["controlnet"]["text"]["bertscore"]["mean"] == pytest.approx(bs)


def test_bad_inputs_give_typed_errors(setup, tmp_path):
    ck = setup["ck"]
    base = dict(
        em.DEFAULTS, data=setup["audio"], out=tmp_path / "x", seeds=1, steps=1, progress=False, plot=False
    )
    with pytest.raises(CheckpointError, match="stage 'fgd_ae'"):  # a wrong-kind checkpoint as the backbone
        em.evaluate(base | {"ckpt": ck["fgd_ae"]})
    with pytest.raises(CheckpointError, match="does not exist"):
        em.evaluate(base | {"ckpt": tmp_path / "missing.pt"})
    with pytest.raises(CheckpointError, match="expects a checkpoint of stage 'controlnet'"):
        em.evaluate(base | {"ckpt": ck["backbone"], "controlnet": ck["joint"]})
    with pytest.raises(DataError, match="manifest not found"):
        em.evaluate(base | {"ckpt": ck["backbone"], "data": tmp_path})
    with pytest.raises(ConfigError, match="ckpt= is required"):
        em.evaluate(base)
    with pytest.raises(ConfigError, match="beat_variants must be a non-empty list"):
        em.evaluate(base | {"ckpt": ck["backbone"], "beat_variants": ["proact", "dance"]})
    with pytest.raises(ConfigError, match="r_precision must be 't2m' or 'proact'"):
        em.evaluate(base | {"ckpt": ck["backbone"], "r_precision": "tmr"})
    with pytest.raises(ConfigError, match="text_split must be 'test' or 'val'"):
        em.evaluate(base | {"ckpt": ck["backbone"], "text_split": "train"})
    with pytest.raises(ConfigError, match="unknown option"):
        em.main(["ckpt=x", "stepz=3"])
    # a text corpus whose test clips have no captions (an audio corpus passed as text_data)
    with pytest.raises(DataError, match="without captions"):
        em.evaluate(
            base
            | {
                "ckpt": ck["backbone"],
                "controlnet": ck["controlnet"],
                "text_data": setup["audio"],
                "max_clips": 2,
            }
        )


def test_text_rows_on_the_val_split(setup, tmp_path):
    """text_split=val scores the text rows on the val clips (a recipe is chosen there), and says so."""
    ck = setup["ck"]
    over = dict(controlnet=ck["controlnet"], joint=None, diffusion=None, seeds=1, steps=1)
    res = em.evaluate(
        em.DEFAULTS
        | dict(ckpt=ck["backbone"], fgd_ae=ck["fgd_ae"], retrieval=ck["retrieval"], data=setup["audio"])
        | dict(text_data=setup["text"], text_split="val", max_clips=2, baselines=False, plot=False)
        | dict(out=tmp_path / "val", progress=False, n_samples=0, **over)
    )
    val_ids = [
        c["id"]
        for c in json.loads((setup["text"] / "manifest.json").read_text())["clips"]
        if c["split"] == "val"
    ]
    assert res["text"]["split"] == "val" and res["text"]["test_clips"] == len(val_ids) == 2
    assert "2 val clips of" in (tmp_path / "val" / "REPORT.md").read_text()


def test_diffusion_checkpoint_keeps_its_prediction_type(setup, tmp_path):
    from proact.inference import load_generator
    from proact.training.checkpoint import read_export, save_export

    export = read_export(setup["ck"]["diffusion"])
    export["config"]["diffusion"]["prediction"] = "v"
    path = save_export(tmp_path / "v.pt", export)
    assert load_generator(path, steps=2).diffusion["prediction"] == "v"
    assert load_generator(setup["ck"]["diffusion"], steps=2).diffusion["prediction"] == "epsilon"


def test_half_the_gt_clips_frozen_lowers_every_beat_variant(setup):
    """Issue 23's target: replacing half the GT clips by the mean pose must not raise BeatAlign
    (it used to: 0.580 -> 0.720, the frozen clips were dropped); every variant <= 0.6 x GT's."""
    corpus = _all_splits(setup["audio"])
    scorer = em.AudioScorer(corpus, None, dict(em.DEFAULTS))
    gt = scorer.score(corpus.motion)
    half = corpus.motion.copy()
    half[::2] = corpus.stats["motion_mean"]
    frozen = scorer.score(half)
    for v in ("proact", "fact", "bailando", "emage_bc"):
        assert gt[f"beat_align_{v}"] > 0.05, v
        assert frozen[f"beat_align_{v}"] <= 0.6 * gt[f"beat_align_{v}"], (
            v,
            frozen[f"beat_align_{v}"],
            gt[f"beat_align_{v}"],
        )
        assert frozen[f"clips_without_motion_beats_{v}"] >= corpus.n // 2
    assert frozen["clips_scored"] == corpus.n


def test_nan_motion_is_a_typed_error_naming_the_clip(setup):
    corpus = em.load_corpus(setup["audio"], "data")
    scorer = em.AudioScorer(corpus, None, dict(em.DEFAULTS))
    bad = corpus.motion.copy()
    bad[2, 10, 0] = np.nan
    with pytest.raises(DataError, match=f"clip {corpus.clips[2]['id']}: motion contains NaN"):
        scorer.score(bad)
    with pytest.raises(DataError, match="shorter than the beat window"):
        scorer.score(corpus.motion[:, :12])
