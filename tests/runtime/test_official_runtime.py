"""The authors' released model through proact's tools without code changes (issue 28): a model.pt
written by the importer from the committed fixtures (tests/data/official_model/) in the deployment
check on the 29-DoF G1, in the motion evaluation's loader and in the live service; the runtime's
``features=`` switch and its refusals; the 31-value layout; the ``robot=g1_29dof`` option."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("mujoco")

from proact.errors import CheckpointError, MotionError, RobotError  # noqa: E402
from proact.motion.g1_format import G1_23_JOINTS, G1_29_JOINTS, G1MotionFormat  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
CHUNK, OVERLAP = 15, 8  # the fixture's network has a 24-frame window: 15 + 8 fits


def _official_features(wave: np.ndarray, sr: int) -> np.ndarray:
    from proact.audio.official_runtime import OfficialRuntimeFeatures

    ex = OfficialRuntimeFeatures(sr, CHUNK)
    return np.concatenate([ex.push(wave), ex.flush()])


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> Path:
    """The fixture's audio model imported as their trainer saves it, with stats: motion std 10
    degrees, audio mean/std of the release's features on a synthesised session."""
    import torch

    from proact.data.official.model_ckpt_import import import_release
    from proact.runtime.session import synthesize_session
    from tests.motion.test_official_model import DATA, _files

    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("official")
    with np.load(DATA) as z:
        fx = {k: z[k] for k in z.files}
    ckpt, cfg = _files(root, fx, controlnet=False)
    s = synthesize_session(3.0, seed=0)
    f = _official_features(s.audio[0], s.sr)
    np.savez(
        root / "stats.npz",
        motion_mean=np.zeros(31),
        motion_std=np.full(31, 10.0),
        audio_mean=f.mean(0),
        audio_std=f.std(0) + 1e-3,
    )
    import_release(ckpt, cfg, root / "model.pt", stats=root / "stats.npz")
    return root / "model.pt"


def _cmd(imported: Path, out: Path, *extra: str) -> list[str]:
    return [
        "check",
        f"ckpt={imported}",
        "session=synth:3",
        f"chunk_frames={CHUNK}",
        f"overlap={OVERLAP}",
        "steps=2",
        "cognitive=none",
        "render=false",
        "dtype=fp32",
        f"out={out}",
        *extra,
    ]


def test_imported_model_runs_the_deployment_check_on_the_29_dof_g1(imported, tmp_path, g1_mjcf):
    """``python -m proact.runtime check robot=g1_29dof`` on the imported model: the release's
    features (chosen from the checkpoint's record), 29 joints simulated, the waist roll/pitch
    and wrist pitch/yaw driven by the model, the 14 hand values recorded."""
    from proact.data.official.motion_layout import HAND_INDEX, OFFICIAL_31
    from proact.runtime.__main__ import main

    assert g1_mjcf.name == "g1_23dof.xml"  # the 29-DoF file is found beside it (configs/robot/g1_29dof.yaml)
    rc = main(_cmd(imported, tmp_path, "robot=g1_29dof"))
    assert rc in (0, 1)  # random weights: the verdict is the check's business, not this test's
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["runtime"]["features"]["layout"] == "official"
    assert res["runtime"]["feature_latency_frames"] == CHUNK + 1
    assert res["robot"]["joint_names"] == G1_29_JOINTS
    assert res["exercised"]["frames_simulated"] == 90 and res["runtime"]["late_chunks"] >= 0
    motion, hands = np.load(tmp_path / "motion.npy"), np.load(tmp_path / "hands.npy")
    assert motion.shape == (90, 29 + 6) and hands.shape == (90, len(HAND_INDEX))
    extra = [G1_29_JOINTS.index(j) for j in G1_29_JOINTS if j not in G1_23_JOINTS]
    assert np.abs(motion[:, extra]).max() > 0.01 and np.abs(hands).max() > 0.1
    assert np.all(motion[:, :12] == 0)  # legs are not in the release's vector: the sim holds them
    # the robot tracked them: the 29-DoF joints are among the simulated upper body
    assert set(res["robot"]["tracking_rmse_per_joint"]) == set(G1_29_JOINTS[12:]) and len(OFFICIAL_31) == 31


def test_a_features_setting_that_disagrees_with_the_checkpoint_is_refused(imported, tmp_path, capsys):
    """features=proact on the release's model, and features=official on a proact record: a
    CheckpointError naming both records, before anything runs."""
    from proact.runtime.__main__ import main
    from proact.runtime.factories import feature_record, resolve_features

    assert main(_cmd(imported, tmp_path, "features=proact")) == 2
    err = capsys.readouterr().err
    assert "trained on the 'official' feature layout" in err and "runtime computes tempogram=" in err
    assert "differs in layout" in err and "features=proact" in err
    assert not (tmp_path / "results.json").exists()
    proact_record = feature_record("proact", "causal")
    with pytest.raises(CheckpointError, match="official"):
        resolve_features("official", proact_record, "causal", "m.pt")
    assert resolve_features("auto", proact_record, "causal") == "proact"
    assert resolve_features("official", feature_record("official", "causal"), "causal") == "official"
    with pytest.raises(Exception, match="auto, proact, official"):
        resolve_features("mel", proact_record, "causal")


def _g1_corpus(root: Path, robot: str, features: str) -> Path:
    """A two-clip G1 corpus of ``robot``'s format whose audio features are ``features``' layout."""
    from proact.audio.offline import extract_features
    from proact.data.clips import Clip, write_clips
    from proact.runtime.factories import feature_record
    from proact.runtime.session import synthesize_session

    fmt = G1MotionFormat.for_robot(robot)
    s = synthesize_session(5.0, seed=1)
    feats = _official_features if features == "official" else extract_features
    a, u = feats(s.audio[0], s.sr)[:150], feats(s.audio[1], s.sr)[:150]  # the corpus' 150-frame clips
    t = np.arange(150) / 30
    angles = 0.1 * np.sin(t[:, None] + np.arange(fmt.num_joints)[None])
    motion = fmt.encode(angles, np.tile([0.0, 0.0, 0.793], (150, 1)))
    clips = [
        Clip(clip_id=f"c{i}", split=sp, motion=motion, audio_agent=a, audio_user=u)
        for i, sp in enumerate(("train", "test", "test"))
    ]
    write_clips(
        root,
        clips,
        corpus="g1_official_test",
        motion_format=fmt.to_dict(),
        config={"features": feature_record(features, "causal")},
    )
    return root


def test_imported_model_loads_in_the_motion_evaluation(imported, tmp_path):
    """eval motion's loader: the 31 values become the corpus robot's G1 vectors; a corpus of
    proact's features is refused naming both records; ``python -m proact.eval motion`` scores it."""
    from proact.eval.motion.cli import main
    from proact.eval.motion.corpus import generate_clips, load_corpus, load_gen

    cfg = {"window": CHUNK + OVERLAP, "overlap": OVERLAP, "guidance": 1.0, "guidance_until": 1.0}
    root = _g1_corpus(tmp_path / "c29", "g1_29dof", "official")
    corpus = load_corpus(root, "data")
    gen = load_gen(imported, "ckpt", "backbone", corpus, cfg, steps=2)
    out = generate_clips(gen, corpus.audio_agent, corpus.audio_user, seed=0, progress=False)
    assert out.shape == (2, 150, 35) and np.isfinite(out).all()
    assert gen.hands().shape == (150, 14)  # the last clip's hand values
    wrong = load_corpus(_g1_corpus(tmp_path / "cp", "g1_23dof", "proact"), "data")
    with pytest.raises(CheckpointError, match=r"'official' feature layout.*runtime computes tempogram"):
        load_gen(imported, "ckpt", "backbone", wrong, cfg, steps=2)
    assert (
        main(
            [
                f"ckpt={imported}",
                f"data={root}",
                "seeds=1",
                "steps=2",
                f"window={CHUNK + OVERLAP}",
                f"overlap={OVERLAP}",
                "baselines=false",
                "progress=false",
                f"out={tmp_path / 'eval'}",
            ]
        )
        == 0
    )
    res = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert res["corpus"]["test_clips"] == 2 and "backbone" in res["systems"]


def test_imported_model_streams_from_the_live_service(imported, tmp_path, g1_mjcf):
    """``python -m proact.runtime serve`` on the imported model: clients get the 29-DoF G1's
    named joint vectors (robot=g1_29dof), generated on the release's features."""
    import asyncio

    from proact.runtime.receive import receive_ws
    from tests.runtime.test_serve import _free_port, _http

    port = _free_port()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "proact.runtime",
            "serve",
            f"ckpt={imported}",
            "session=synth:20",
            f"port={port}",
            "steps=2",
            f"chunk_frames={CHUNK}",
            f"overlap={OVERLAP}",
            "dtype=fp32",
            "robot=g1_29dof",
            "vad=energy",
            "budget_s=0.5",
            f"out={tmp_path}",
        ],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.time() + 90
        while time.time() < deadline:
            try:
                _http("GET", port, "/health")
                break
            except Exception:  # noqa: BLE001 - not up yet
                assert proc.poll() is None, proc.stdout.read() if proc.stdout else ""
                time.sleep(0.3)
        got = asyncio.run(receive_ws(f"ws://127.0.0.1:{port}/motion", frames=30, timeout_s=30.0))
        proc.send_signal(signal.SIGTERM)  # the service reports and exits 0
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert got["hello"]["format"] == "g1_joint_angles" and got["hello"]["joint_names"] == G1_29_JOINTS
    assert got["received"] == 30 and np.asarray(got["values"]).shape == (30, 35)
    rep = json.loads((tmp_path / "results.json").read_text())
    assert rep["error"] is None and rep["runtime"]["features"]["layout"] == "official"


def test_official_features_in_blocks_equal_whole_windows():
    """The runtime's view of the release's features: any block size gives the frames of whole
    one-chunk windows pushed into the release's extractor; the end releases the rest, so a
    stream of N samples at 15360 Hz has 1 + N // 512 frames."""
    from proact.audio.official import SR, OfficialStreamingFeatures
    from proact.audio.official_runtime import OfficialRuntimeFeatures

    rng = np.random.default_rng(0)
    sr = 16000
    y = (0.3 * np.sin(2 * np.pi * 220 * np.arange(2 * sr) / sr) + 0.05 * rng.standard_normal(2 * sr)).astype(
        np.float32
    )
    ex = OfficialRuntimeFeatures(sr, CHUNK)
    got = [ex.push(y[a : a + 1600]) for a in range(0, len(y), 1600)]  # 0.1 s blocks
    assert sum(len(g) for g in got[:4]) == 0 and len(got[4]) == CHUNK  # the first window at 0.5 s
    got.append(ex.flush())
    ref = OfficialStreamingFeatures()
    w = sr * CHUNK // 30
    want = [ref.push_window(y[a : a + w], sr)[0] for a in range(0, len(y), w)]
    want.append(ref.finish())
    np.testing.assert_array_equal(np.concatenate(got), np.concatenate(want))
    assert len(np.concatenate(got)) == 1 + (2 * SR) // 512
    assert ex.latency_frames == CHUNK + 1 and ex.features["layout"] == "official"


def test_the_31_values_map_onto_each_robot():
    """waist 3 + 2 x (arm 7 + hand 7): degrees -> radians on the joint of the same name; the
    G1-23 leaves six values unplayed; the hands pass through; the inverse restores the values."""
    from proact.data.official.motion_layout import HAND_INDEX, OFFICIAL_31, from_joints, to_joints

    assert OFFICIAL_31[:3] == ["waist_yaw", "waist_roll", "waist_pitch"]
    assert OFFICIAL_31[3:10] == [
        f"left_{j}"
        for j in (
            "shoulder_pitch",
            "shoulder_roll",
            "shoulder_yaw",
            "elbow",
            "wrist_roll",
            "wrist_pitch",
            "wrist_yaw",
        )
    ]
    assert OFFICIAL_31[10:17] == [
        f"left_hand_{j}"
        for j in ("thumb_0", "thumb_1", "thumb_2", "middle_0", "middle_1", "index_0", "index_1")
    ]
    assert (
        OFFICIAL_31[17:] == [n.replace("left", "right") for n in OFFICIAL_31[3:17]] and len(HAND_INDEX) == 14
    )
    x = np.random.default_rng(0).uniform(-30, 30, (5, 31))
    s29 = to_joints(x, "g1_29dof")
    assert s29.unplayed == [] and s29.angles.shape == (5, 29)
    np.testing.assert_allclose(
        s29.angles[:, G1_29_JOINTS.index("right_wrist_yaw_joint")],
        np.radians(x[:, OFFICIAL_31.index("right_wrist_yaw")]),
    )
    np.testing.assert_allclose(from_joints(s29.angles, "g1_29dof", s29.hands), x, atol=1e-12)
    s23 = to_joints(x, "g1_23dof")
    assert s23.unplayed == [
        "waist_roll",
        "waist_pitch",
        "left_wrist_pitch",
        "left_wrist_yaw",
        "right_wrist_pitch",
        "right_wrist_yaw",
    ]
    np.testing.assert_allclose(
        s23.angles[:, G1_23_JOINTS.index("left_elbow_joint")],
        np.radians(x[:, OFFICIAL_31.index("left_elbow")]),
    )
    np.testing.assert_array_equal(s23.hands, x[:, HAND_INDEX])
    with pytest.raises(MotionError, match=r"\(T, 31\)"):
        to_joints(x[:, :29], "g1_29dof")
    with pytest.raises(MotionError, match="NaN"):
        to_joints(np.full((1, 31), np.nan), "g1_23dof")


def test_robot_g1_29dof_simulates_every_joint_and_finds_its_mjcf(g1_mjcf, tmp_path, monkeypatch):
    """SimG1(robot=g1_29dof) tracks a wrist-yaw and waist-pitch target; the 29-DoF MJCF is
    $PROACT_G1_29DOF_MJCF, else g1_29dof.xml beside $PROACT_G1_MJCF; a 23-DoF file is refused
    naming the six joints it lacks; the motion format round-trips with its 29 joints."""
    from proact.motion.formats import get_motion_format
    from proact.robot.g1 import resolve_g1_mjcf
    from proact.robot.sim import SimG1

    assert resolve_g1_mjcf(robot="g1_29dof") == g1_mjcf.parent / "g1_29dof.xml"
    sim = SimG1(robot="g1_29dof", meshes=False)
    target = sim.stand.copy()
    for name, v in (("left_wrist_yaw_joint", 0.3), ("waist_pitch_joint", 0.1)):
        target[sim.g1.joint_index(name)] = v
    rep = sim.run_motion(np.tile(target, (45, 1)))
    q = rep.per_frame["q"][-1]
    assert abs(q[sim.g1.joint_index("left_wrist_yaw_joint")] - 0.3) < 0.03
    assert abs(q[sim.g1.joint_index("waist_pitch_joint")] - 0.1) < 0.03
    assert rep.range_violations == 0 and rep.joint_names == G1_29_JOINTS
    with pytest.raises(RobotError, match="missing joints.*waist_roll_joint.*right_wrist_yaw_joint"):
        SimG1(robot="g1_29dof", mjcf=str(g1_mjcf), meshes=False)
    monkeypatch.setenv("PROACT_G1_29DOF_MJCF", str(tmp_path / "none.xml"))
    with pytest.raises(RobotError, match="PROACT_G1_29DOF_MJCF does not exist"):
        resolve_g1_mjcf(robot="g1_29dof")
    with pytest.raises(RobotError, match="unknown robot 'g1_31'"):
        SimG1(robot="g1_31")
    fmt = get_motion_format(G1MotionFormat.for_robot("g1_29dof").to_dict())
    assert fmt.robot == "g1_29dof" and fmt.dim == 35 and fmt.name == "g1_29"
    with pytest.raises(
        MotionError, match="different joint order .29 joints, the order of none of g1_23dof, g1_29dof"
    ):
        get_motion_format({**fmt.to_dict(), "joint_names": G1_29_JOINTS[::-1]})


def test_one_key_and_shape_check_serves_proact_and_renamed_imports():
    """proact.core.export.check_state_dict: proact's loader (same names) and the release's
    importer (a key map to the file's names) report missing, unexpected and misshapen keys alike."""
    import torch

    from proact.core.export import check_state_dict, load_state_dict_checked

    net = torch.nn.Sequential(torch.nn.Linear(3, 2), torch.nn.Linear(2, 1))
    bad = {
        "0.weight": torch.zeros(2, 4),
        "0.bias": torch.zeros(2),
        "1.weight": torch.zeros(1, 2),
        **{f"x{i}": torch.zeros(1) for i in range(14)},
    }
    with pytest.raises(CheckpointError) as e:
        load_state_dict_checked(net, bad, "m.pt")
    msg = str(e.value)
    assert msg.startswith(
        "m.pt: weights do not fit the network: 1 shape mismatches: 0.weight (2, 4) vs model (2, 3)"
    )
    assert "1 missing keys: 1.bias" in msg and "14 unexpected keys: x0, x1" in msg and "... and 2 more" in msg
    with pytest.raises(
        CheckpointError, match=r"their\.w \(2, 4\) vs model 0\.weight \(2, 3\).*unexpected keys: their\.x"
    ):
        check_state_dict(
            net.state_dict(),
            {**bad, "x0": torch.zeros(1)},
            "c.pt",
            what="does not fit",
            name_of={"0.weight": "their.w", "x0": "their.x"},
        )
    good = {k: torch.zeros_like(v) for k, v in net.state_dict().items()}
    load_state_dict_checked(net, good)
    assert float(net[0].weight.detach().abs().sum()) == 0.0


def test_a_human_model_drives_the_29_dof_g1_through_the_retargeter(tmp_path, g1_mjcf):
    """robot=g1_29dof with a human-format model: the retargeter's IK solves all 29 joints
    (waist roll/pitch and wrist pitch/yaw included), within their ranges; the same retargeter
    writes a 29-DoF clip corpus; a G1-23 model asked for the 29-DoF robot is refused."""
    from test_runtime_loop import export_tiny_g1_generator
    from test_runtime_study import export_tiny_human

    from proact.data.clips import ClipDataset
    from proact.inference import load_generator
    from proact.robot.retarget import RetargetConfig, retarget_corpus
    from proact.runtime.factories import robot_view
    from proact.training.fixtures import write_tiny_corpus

    gen = robot_view(load_generator(export_tiny_human(tmp_path / "bb.pt"), steps=2), "g1_29dof", "bb.pt")
    z = np.zeros((30, 181), np.float32)
    x = gen.step(z, z)
    g = gen.rt.g1
    assert x.shape == (30, 35) and g.joint_names == G1_29_JOINTS and np.isfinite(x).all()
    assert np.all((x[:, :29] >= g.q_lower - 1e-6) & (x[:, :29] <= g.q_upper + 1e-6))
    write_tiny_corpus(tmp_path / "human", n_train=1, n_val=0, n_test=1)
    manifest, pairs = retarget_corpus(tmp_path / "human", tmp_path / "g129", RetargetConfig(robot="g1_29dof"))
    assert manifest["motion_format"]["joint_names"] == G1_29_JOINTS
    r = pairs[0][1]
    assert r.angles.shape[1] == 29 and r.summary()["limit_violations"] == 0
    assert ClipDataset(tmp_path / "g129", "train").motion.shape[-1] == 35
    with pytest.raises(Exception, match="emits g1_23dof joints"):
        robot_view(load_generator(export_tiny_g1_generator(tmp_path / "g1.pt"), steps=2), "g1_29dof", "g1.pt")


def test_official_bvh_reads_to_the_29_dof_format_and_corpus(tmp_path):
    """The authors' G1 BVH carries the 29-DoF hinges: read as robot=g1_29dof they fill waist
    roll/pitch and wrist pitch/yaw (D = 35); ``prepare_official.py robot=g1_29dof`` writes such a corpus."""
    import importlib.util

    from proact.data.bvh.parse import parse_bvh
    from proact.data.official.g1_bvh import format_official_bvh, motion_from_bvh, official_frames
    from tests.data_pkg.test_official_data import HIERARCHY, _write_audio_layout

    if not HIERARCHY.exists():
        pytest.skip(f"the authors' G1 hierarchy is not at {HIERARCHY}")
    from proact.data.official.g1_bvh import read_hierarchy_text

    hierarchy = read_hierarchy_text(HIERARCHY)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, (20, 23))
    extra = {
        n: rng.uniform(-0.4, 0.4, 20)
        for n in (
            "waist_roll",
            "waist_pitch",
            "left_wrist_pitch",
            "left_wrist_yaw",
            "right_wrist_pitch",
            "right_wrist_yaw",
        )
    }
    back = motion_from_bvh(parse_bvh(format_official_bvh(hierarchy, official_frames(q, extra=extra))))
    a29 = back.joint_angles("g1_29dof")
    for n, v in extra.items():
        np.testing.assert_allclose(a29[:, G1_29_JOINTS.index(f"{n}_joint")], v, atol=2e-8)
    np.testing.assert_allclose(a29[:, [G1_29_JOINTS.index(j) for j in G1_23_JOINTS]], q, atol=2e-8)
    assert back.vectors(G1MotionFormat.for_robot("g1_29dof")).shape == (20, 35) and back.vectors().shape == (
        20,
        29,
    )

    spec = importlib.util.spec_from_file_location(
        "prepare_official", REPO / "data_prep" / "prepare_official.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    _write_audio_layout(tmp_path / "raw", hierarchy, seconds=5.0)
    m = mod.main([f"src={tmp_path / 'raw'}", f"out={tmp_path / 'c'}", "robot=g1_29dof", "test=[]", "val=[]"])
    assert m["motion_dim"] == 35 and m["motion_format"]["joint_names"] == G1_29_JOINTS


def test_29_dof_angles_in_the_authors_csv_and_bvh(tmp_path):
    """retarget_to_g1.py's csv and official_bvh outputs carry all 29 hinges of a 29-DoF clip:
    the CSV's and the BVH's waist roll/pitch and wrist pitch/yaw read back as written."""
    from proact.data.official.g1_bvh import read_official_bvh
    from proact.robot.retarget.export import CSV_JOINTS, hierarchy_path, read_joint_csv, write_outputs
    from tests.data_pkg.test_official_data import HIERARCHY

    q = np.random.default_rng(0).uniform(-0.4, 0.4, (12, 29))
    root = np.tile([0.0, 0.0, 0.793], (12, 1))
    fmts = ["npz", "csv"] + (["official_bvh"] if HIERARCHY.exists() else [])
    write_outputs(
        tmp_path,
        fmts,
        q,
        root,
        G1MotionFormat.for_robot("g1_29dof").encode(q, root),
        hierarchy=HIERARCHY if HIERARCHY.exists() else None,
    )
    back = read_joint_csv(tmp_path / "g1_motion.csv")
    np.testing.assert_array_equal(back["angles"], q[:, [G1_29_JOINTS.index(j) for j in G1_23_JOINTS]])
    other = [n for n in CSV_JOINTS if n not in G1_23_JOINTS]
    for j in ("waist_roll_joint", "right_wrist_yaw_joint"):
        np.testing.assert_array_equal(back["extra"][:, other.index(j)], q[:, G1_29_JOINTS.index(j)])
    if HIERARCHY.exists():
        assert hierarchy_path(HIERARCHY) == HIERARCHY
        m = read_official_bvh(tmp_path / "g1_motion_official.bvh", fps=None)
        np.testing.assert_allclose(m.joint_angles("g1_29dof"), q, atol=2e-8)


def test_the_imported_controlnet_streams_with_a_text_encoder_that_fits(tmp_path):
    """The release's ControlNet now streams through proact's StreamingGenerator
    (tests/motion/test_official_control.py, tests/runtime/test_official_controlnet_runtime.py);
    the fixture's branch reads 24-d caption tokens, so loading it with the release's recorded
    CLIP (512-d) is a CheckpointError naming both sizes (the checkpoint has no projection)."""
    from proact.data.official.model_ckpt_import import import_release
    from proact.inference import load_generator
    from tests.motion.test_official_model import DATA, _files

    with np.load(DATA) as z:
        fx = {k: z[k] for k in z.files}
    ckpt, cfg = _files(tmp_path, fx, controlnet=True)
    import_release(ckpt, cfg, tmp_path / "cn.pt")
    with pytest.raises(CheckpointError, match=r"reads 24-d caption tokens and carries no projection.*512-d"):
        load_generator(tmp_path / "cn.pt", window=CHUNK + OVERLAP, overlap=OVERLAP)
