"""synthdyad: determinism, ground-truth alignment, joint limits, smoothness, corpus layout."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from proact import FPS
from proact.data import synthdyad as sd

pytest.importorskip("scipy")


@pytest.fixture(scope="module")
def fmt():
    return sd.motion_format()


@pytest.fixture(scope="module")
def rig(fmt):
    return sd.BodyRig(fmt.skeleton)


@pytest.fixture(scope="module")
def sessions(fmt, rig):
    return [sd.make_session(0, k, rig=rig, fmt=fmt) for k in range(3)]


def test_same_seed_same_session_other_seed_differs(fmt, rig, sessions) -> None:
    again = sd.make_session(0, 1, rig=rig, fmt=fmt)
    np.testing.assert_array_equal(again.vectors, sessions[1].vectors)
    np.testing.assert_array_equal(again.audio, sessions[1].audio)
    assert again.timeline.turns == sessions[1].timeline.turns
    other = sd.make_session(1, 1, rig=rig, fmt=fmt)
    assert other.vectors.shape == sessions[1].vectors.shape
    assert not np.allclose(other.vectors, sessions[1].vectors)
    assert not np.allclose(other.audio, sessions[1].audio)
    # sessions of one seed differ from each other too
    assert not np.allclose(sessions[0].vectors, sessions[1].vectors)


def test_conversation_structure(sessions) -> None:
    for s in sessions:
        tl = s.timeline
        assert s.audio.shape == (2, round(sd.SESSION_CLIPS * sd.CLIP_S * sd.SR))
        assert {w for w, _, _ in tl.turns} == {"agent", "user"}
        # turns do not overlap and leave silence between them
        spans = sorted((a, b) for _, a, b in tl.turns)
        assert all(b0 < a1 for (_, b0), (a1, _) in zip(spans, spans[1:], strict=False))
        for who in ("agent", "user"):
            sy = tl.syllables(who, include_backchannels=False)
            speech = sum(e - a for w, a, e in tl.turns if w == who)
            rate = len(sy) / speech
            assert 3.5 < rate < 7.0, rate  # syllables per second of speech
            assert 0.2 < np.mean([x.stressed for x in sy]) < 0.6
        # silence between turns is quiet, speech is loud, in each stream
        agent = s.audio[0]
        idle = [(b + 0.1, a - 0.1) for (_, b), (a, _) in zip(spans, spans[1:], strict=False) if a - b > 0.3]
        idle_rms = np.sqrt(
            np.mean(np.concatenate([agent[int(x * sd.SR) : int(y * sd.SR)] for x, y in idle]) ** 2)
        )
        talk = np.concatenate(
            [agent[int(a * sd.SR) : int(b * sd.SR)] for w, a, b in tl.turns if w == "agent"]
        )
        assert np.sqrt(np.mean(talk**2)) > 30 * idle_rms


def _f0(seg: np.ndarray, sr: int) -> float:
    """Pitch by autocorrelation peak in the 70-400 Hz lag range."""
    seg = seg - seg.mean()
    ac = np.fft.irfft(np.abs(np.fft.rfft(seg, 2 * len(seg))) ** 2)[: len(seg)]
    lo, hi = int(sr / 400), int(sr / 70)
    return sr / (lo + int(np.argmax(ac[lo:hi])))


def test_stressed_syllables_are_louder_and_higher(sessions) -> None:
    s = sessions[0]
    wave = s.audio[0].astype(np.float64)
    loud, pitch = {True: [], False: []}, {True: [], False: []}
    for x in s.timeline.syllables("agent", include_backchannels=False):
        seg = wave[int(x.onset * sd.SR) : int(x.end * sd.SR)]
        loud[x.stressed].append(np.sqrt(np.mean(seg**2)))
        pitch[x.stressed].append(_f0(seg, sd.SR))
    assert np.median(loud[True]) > 1.5 * np.median(loud[False])
    assert np.median(pitch[True]) > 1.1 * np.median(pitch[False])


def _beat_scores(sessions, fmt, shift_s: float) -> tuple[float, float]:
    """BeatAlign of agent motion vs its own stressed syllables, motion shifted by shift_s."""
    from proact.eval.metrics import beat_align, motion_beats
    from proact.motion.skeleton import upper_body_indices

    ub = upper_body_indices(fmt.skeleton)
    motion_side, audio_side = [], []
    for s in sessions:
        pos = fmt.positions(s.vectors.astype(np.float64))
        beats = motion_beats(pos, fps=FPS, joints=ub) + shift_s
        stresses = s.timeline.stresses("agent")
        motion_side.append(beat_align(beats, stresses))
        audio_side.append(beat_align(beats, stresses, side="audio"))
    return float(np.mean(motion_side)), float(np.mean(audio_side))


def test_beats_align_with_stresses(sessions, fmt) -> None:
    m0, a0 = _beat_scores(sessions, fmt, 0.0)
    m5, a5 = _beat_scores(sessions, fmt, 0.5)
    print(
        f"BeatAlign motion-side {m0:.3f} (shifted 0.5 s: {m5:.3f}); audio-side {a0:.3f} (shifted: {a5:.3f})"
    )
    assert m0 > 0.5 and a0 > 0.75
    assert m0 > m5 + 0.2 and a0 > a5 + 0.3
    # the recorded beats are the stresses that fall inside agent turns
    for s in sessions:
        times = np.array([b.time for b in s.truth["beats"]])
        np.testing.assert_allclose(times, s.timeline.stresses("agent"))


def test_beats_scale_with_loudness(sessions, fmt) -> None:
    """Louder stresses get bigger strokes: wrist speed peak before the stress vs the
    syllable amplitude, over all beats."""
    amps, peaks = [], []
    for s in sessions:
        pos = fmt.positions(s.vectors.astype(np.float64))
        idx = [fmt.skeleton.index("LeftWrist"), fmt.skeleton.index("RightWrist")]
        speed = np.linalg.norm(np.diff(pos[:, idx], axis=0), axis=-1).max(-1) * FPS
        stressed = {round(x.onset, 6): x.amp for x in s.timeline.syllables("agent", False) if x.stressed}
        for b in s.truth["beats"]:
            f = int(round(b.time * FPS))
            if f > 12:
                amps.append(stressed[round(b.time, 6)])
                peaks.append(speed[f - 12 : f].max())
    assert np.corrcoef(amps, peaks)[0, 1] > 0.3


def test_motion_within_limits_and_smooth(sessions, fmt, rig) -> None:
    lim = rig.limits()
    for s in sessions:
        ang = sd.vectors_to_angles(rig, s.vectors, fmt)
        assert np.all(ang >= lim[None, :, :, 0] - 1e-4) and np.all(ang <= lim[None, :, :, 1] + 1e-4)
        pos = fmt.positions(s.vectors.astype(np.float64))
        vel = np.diff(pos, axis=0) * FPS
        acc = np.diff(vel, axis=0) * FPS
        speed, accel = np.linalg.norm(vel, axis=-1), np.linalg.norm(acc, axis=-1)
        # a brisk beat peaks at ~3 m/s and stops hard at the stroke end (tens of m/s^2 at
        # the hand), but a glitch (a one-frame jump) would give tens of m/s and thousands of m/s^2
        assert speed.max() < 4.5 and np.percentile(speed.max(1), 99) < 3.5
        assert accel.max() < 100.0 and np.percentile(accel.max(1), 99) < 55.0
        # no frame-to-frame jumps in any channel
        assert np.abs(np.diff(s.vectors, axis=0)).max() < 0.25
        # feet stay planted while the body sways
        toes = pos[:, [fmt.skeleton.index("LeftToe"), fmt.skeleton.index("RightToe")]]
        assert np.ptp(toes[..., 1], axis=0).max() < 0.02


def test_listening_nods_during_user_turns(sessions, fmt) -> None:
    head = fmt.skeleton.index("Head")
    for s in sessions:
        nods = s.truth["nods"]
        assert nods, "no listening nods"
        ang = sd.vectors_to_angles(sd.BodyRig(fmt.skeleton), s.vectors, fmt)
        for t in nods:
            f = int(round(t * FPS))
            if 10 <= f < len(ang) - 10:
                assert ang[f, head, 0] < ang[f - 9, head, 0] - np.deg2rad(2)  # head is down at the nod


def _load_prepare():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "prep", Path(__file__).resolve().parents[2] / "data_prep" / "prepare_synthetic.py"
    )
    prep = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(prep)
    return prep


@pytest.fixture(scope="module")
def prepared(tmp_path_factory):
    """The prepare script's output for 17 audio clips (3 sessions: train, val, test)."""
    out = tmp_path_factory.mktemp("prep")
    t0 = time.perf_counter()
    result = _load_prepare().main([f"out={out}", "n_clips=17", "n_text_clips=0", "progress=0"])
    print(f"17 clips in {time.perf_counter() - t0:.1f} s")
    return out, result


def test_build_corpus_layout_and_truth(prepared) -> None:
    from proact.audio.wav import load_wav
    from proact.data.bvh.convert import bvh_to_vectors
    from proact.data.bvh.parse import read_bvh
    from proact.data.clips import ClipDataset, read_manifest

    out, result = prepared
    root = out / "synthdyad"
    m = read_manifest(root)
    assert {k: v["n_clips"] for k, v in m["splits"].items()} == {"train": 6, "val": 6, "test": 5}
    assert m["motion_dim"] == 78 and m["audio_sr"] == sd.SR and m["config"]["seed"] == 0
    ds = ClipDataset(root, "test")
    item = ds[0]
    assert item["motion"].shape == (150, 78) and item["audio_agent"].shape == (150, 181)
    truth = item["meta"]
    assert all(0 <= t < 5 for t in truth["stresses_agent"] + truth["stresses_user"])
    assert all(0 <= a <= b <= 5 for _, a, b in truth["turns"])
    # exported files open with the generic readers and match the clip
    clip = m["export"][0]
    wav, sr = load_wav(root / "export" / f"{clip}.wav", expect_channels=2, expect_sr=sd.SR)
    assert wav.shape == (2, 5 * sd.SR)
    np.testing.assert_allclose(sd.clip_audio(0, clip), wav, atol=2.0 / 32767)  # rebuilt = exported (16-bit)
    soundfile = pytest.importorskip("soundfile")  # libsndfile reads it too
    data, sr2 = soundfile.read(root / "export" / f"{clip}.wav")
    assert sr2 == sd.SR and data.shape == (5 * sd.SR, 2)
    x, _ = bvh_to_vectors(read_bvh(root / "export" / f"{clip}.bvh"), sd.motion_format())
    i = [c["id"] for c in ds.clips].index(clip)
    np.testing.assert_allclose(x[:, :72], ds[i]["motion"][:, :72], atol=1e-4)
    # audio features: syllable onsets carry more onset strength in the speaker's stream
    onset = item["audio_agent"][:, 52]
    frames = [int(t * FPS) for t in truth["syllables_agent"]]
    if frames:
        assert onset[frames].mean() > np.median(onset)
    # the summary reports the ground-truth beat alignment, aligned above shifted
    ba = result["corpora"]["synthdyad"]["beat_align"]
    assert ba["n_clips"] >= 1 and ba["audio"] > ba["audio_shifted"]
    assert "BeatAlign" in (out / "synthdyad_summary.md").read_text()


def test_features_follow_who_is_speaking(prepared) -> None:
    """MFCC-0 (log energy) of each stream is high while that party talks and low while
    the other does: the two streams carry the turn-taking the motion reacts to."""
    from proact.data.clips import ClipDataset

    ds = ClipDataset(prepared[0] / "synthdyad", "train")
    own, other = {"agent": [], "user": []}, {"agent": [], "user": []}
    for i in range(len(ds)):
        item = ds[i]
        for who, a, b in item["meta"]["turns"]:
            fr = slice(int(a * FPS) + 2, int(b * FPS) - 2)
            for stream in ("agent", "user"):
                (own if stream == who else other)[stream].append(item[f"audio_{stream}"][fr, 0])
    for stream in ("agent", "user"):
        assert np.concatenate(own[stream]).mean() > np.concatenate(other[stream]).mean() + 50


def test_prepare_script_is_idempotent(prepared) -> None:
    from proact.errors import ConfigError

    out, first = prepared
    assert not first["corpora"]["synthdyad"]["skipped"]
    stamp = (out / "synthdyad" / "manifest.json").stat().st_mtime_ns
    prep = _load_prepare()
    again = prep.main([f"out={out}", "n_clips=17", "n_text_clips=0", "progress=0"])
    assert again["corpora"]["synthdyad"]["skipped"]
    assert (out / "synthdyad" / "manifest.json").stat().st_mtime_ns == stamp
    assert json.loads((out / "synthdyad_results.json").read_text())["corpora"]["synthdyad"]["skipped"]
    with pytest.raises(ConfigError, match="unknown key"):
        prep.main([f"out={out}", "n_clip=6"])
    with pytest.raises(ConfigError, match="integer"):
        prep.main([f"out={out}", "seed=x"])


@pytest.mark.slow
def test_default_size_generation_time(tmp_path: Path) -> None:
    import yaml

    cfg = Path(__file__).resolve().parents[2] / "configs" / "data_prep" / "prepare_synthetic.yaml"
    n = int(yaml.safe_load(cfg.read_text())["n_clips"])
    t0 = time.perf_counter()
    c0 = time.process_time()
    m = sd.build_synthdyad(tmp_path / "sd", seed=0, n_clips=n, progress=False)
    cpu = time.process_time() - c0
    print(f"{n} clips: {time.perf_counter() - t0:.1f} s wall, {cpu:.1f} s CPU")
    assert sum(s["n_clips"] for s in m["splits"].values()) == n
    # CPU time, not wall time: the default corpus must build well under a minute even when
    # the machine is shared (make test-all only; the figure itself is in the prepare summary)
    assert cpu < 60


# ----------------------------------------------------------------------------- text-motion
def test_gesture_library_and_captions() -> None:
    assert len(sd.GESTURES) >= 12
    for name in (
        "wave",
        "nod",
        "head_shake",
        "point_left",
        "point_right",
        "palms_up_welcome",
        "shrug",
        "thumbs_up",
        "beckon",
        "stop_palm",
        "hand_on_chest",
        "raise_both_hands",
    ):
        assert name in sd.GESTURES
    seen: set[str] = set()
    for name, spec in sd.GESTURES.items():
        assert set(spec.captions) == set(sd.CAPTION_KINDS)
        for kind, texts in spec.captions.items():
            assert len(texts) >= 3 and len(set(texts)) == len(texts), (name, kind)
            for t in texts:
                filled = t.format(side="left", hand="left hand")
                assert filled.endswith(".") and filled not in seen, filled
                seen.add(filled)
        train, held = sd.gesture_captions(name, "left", False), sd.gesture_captions(name, "left", True)
        assert len(held) == 3 and not set(train) & set(held)
        if spec.sided:
            assert any("left" in c for c in train) and any(
                "right" in c for c in sd.gesture_captions(name, "right", False)
            )


def test_captions_file_holds_every_caption_in_order() -> None:
    """The packaged captions.json is where the captions come from: each gesture's paraphrases
    are the file's lists, in the file's order (index HELD_OUT_PARAPHRASE is the held-out one)."""
    from importlib import resources

    table = json.loads(
        (resources.files("proact.data.synthdyad") / "captions.json").read_text(encoding="utf-8")
    )
    assert list(table) == list(sd.GESTURES)
    for name, spec in sd.GESTURES.items():
        assert {k: list(v) for k, v in spec.captions.items()} == table[name]
        held = sd.gesture_captions(name, "left", True)
        assert held == [
            table[name][k][sd.HELD_OUT_PARAPHRASE].format(side="left", hand="left hand")
            for k in sd.CAPTION_KINDS
        ]


@pytest.mark.parametrize(
    "content, problem",
    [
        ("{not json", "not valid JSON"),
        ('{"wave": {}}', "do not match the definitions"),
        (None, "caption kinds"),  # one gesture missing its "motion" kind
        ("short", "more than 2 non-empty captions"),  # one kind with only two paraphrases
    ],
)
def test_bad_captions_file_is_a_data_error_naming_it(
    tmp_path: Path, content: str | None, problem: str
) -> None:
    from proact.data.synthdyad.gestures import _SPECS, load_captions
    from proact.errors import DataError

    good = {name: {k: list(v) for k, v in spec.captions.items()} for name, spec in sd.GESTURES.items()}
    assert load_captions(_SPECS, _write(tmp_path / "ok.json", json.dumps(good))) == {
        name: spec.captions for name, spec in sd.GESTURES.items()
    }
    if content is None:
        del good["wave"]["motion"]
        content = json.dumps(good)
    elif content == "short":
        good["nod"]["pose"] = good["nod"]["pose"][:2]
        content = json.dumps(good)
    path = _write(tmp_path / "captions.json", content)
    with pytest.raises(DataError, match=problem) as err:
        load_captions(_SPECS, path)
    assert str(path) in str(err.value)


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_synthdyad_does_not_import_eval_or_cognitive() -> None:
    """synthdyad builds corpora; scoring them lives in proact.eval, which may import data, never
    the reverse. Checked on the imports each module of the package actually names (function-local
    ones included). proact/data/annotate.py still imports cognitive's LLM types: issue 17's
    layering step moves those, this test covers the corpus generator."""
    import ast

    from proact.data import synthdyad

    root = Path(synthdyad.__file__).parent
    files = sorted(root.rglob("*.py"))
    assert len(files) >= 8 and root / "gestures.py" in files
    bad = []
    for f in files:
        for node in ast.walk(ast.parse(f.read_text())):
            names = (
                [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else []
            )
            bad += [(f.name, n) for n in names if n.startswith(("proact.eval", "proact.cognitive"))]
    assert not bad, bad


def _word_runs(text: str, n: int) -> set[tuple[str, ...]]:
    import re

    w = re.findall(r"[a-z']+", text.lower())
    return {tuple(w[i : i + n]) for i in range(len(w) - n + 1)}


def test_heldout_captions_are_not_reworded_train_captions() -> None:
    """Generalisation is measured on held-out wording: no train caption of a gesture may share a
    run of five words with one of its held-out captions, and every kind has at least four train
    wordings (so the text side is learnable from train captions alone)."""
    for name, spec in sd.GESTURES.items():
        for kind in sd.CAPTION_KINDS:
            assert len(spec.captions[kind]) - 1 >= 4, (name, kind)
        for side in ("left", "right"):
            train, held = sd.gesture_captions(name, side, False), sd.gesture_captions(name, side, True)
            for h in held:
                for t in train:
                    shared = _word_runs(h, 5) & _word_runs(t, 5)
                    assert not shared, (name, h, t, shared)


@pytest.fixture(scope="module")
def text_corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("sdt") / "synthdyad_text"
    t0 = time.perf_counter()
    sd.build_synthdyad_text(root, seed=0, n_clips=160, progress=False)
    print(f"160 text clips in {time.perf_counter() - t0:.1f} s")
    return root


def test_text_corpus_splits_and_heldout_captions(text_corpus) -> None:
    from proact.data.clips import ClipDataset, read_manifest

    m = read_manifest(text_corpus)
    assert {k: v["n_clips"] for k, v in m["splits"].items()} == {"train": 128, "val": 16, "test": 16}
    heldout = {c for g in m["gesture_captions"].values() for k in g.values() for c in k["heldout"]}
    train_caps = {c for c in m["clips"] if c["split"] == "train" for c in c["captions"]}
    assert not {t.format(side=s, hand=f"{s} hand") for t in heldout for s in ("left", "right")} & train_caps
    for split in ("val", "test"):
        ds = ClipDataset(text_corpus, split)
        assert {ds[i]["label"] for i in range(len(ds))} == set(sd.GESTURES)  # every gesture in every split
        for i in range(len(ds)):
            spec = sd.GESTURES[ds[i]["label"]]
            assert len(ds[i]["captions"]) == 3
            assert (
                ds[i]["caption"]
                .replace("right", "{side}")
                .replace("left", "{side}")
                .replace("{side} hand", "{hand}")
                in spec.captions["intent"]
                or spec.side
            )
    item = ClipDataset(text_corpus, "train")[0]
    assert abs(float(item["audio_agent"].mean())) < 0.1 and 0.9 < float(item["audio_agent"].std()) < 1.1


def test_gesture_identity_is_recoverable_from_motion(text_corpus) -> None:
    """A nearest-neighbour classifier on whole-clip angle statistics recovers the label of
    held-out clips: the gestures are distinct and the labels match the motion."""
    from proact.data.clips import ClipDataset
    from proact.eval.synthdyad import GestureClassifier

    clf = GestureClassifier.from_corpus(text_corpus, "train")
    te = ClipDataset(text_corpus, "test")
    pred = [clf.predict(te.motion[i]) for i in range(len(te))]
    truth = [c["label"] for c in te.clips]
    acc = np.mean([p == t for p, t in zip(pred, truth, strict=True)])
    print(f"gesture classifier accuracy on the test split: {acc:.3f}")
    assert acc >= 0.8, list(zip(pred, truth, strict=True))
    # predictions spread over the gestures, not one catch-all label
    assert len(set(pred)) >= 0.75 * len(sd.GESTURES)
    # and the span is where the motion is: more movement inside than outside
    tr = ClipDataset(text_corpus, "train")
    for i in range(0, len(tr), 7):
        x, (f0, f1) = tr[i]["motion"], tr[i]["meta"]["gesture"]["span"]
        v = np.abs(np.diff(x[:, :72], axis=0)).sum(1)
        outside = np.concatenate([v[: max(f0 - 1, 0)], v[f1 + 1 :]])
        assert v[f0:f1].mean() > 2 * (outside.mean() if outside.size else 0)


def test_gesture_side_and_direction(fmt, rig) -> None:
    sk = fmt.skeleton
    for i in range(6):
        x, truth = sd.make_gesture_clip(0, i, "thumbs_up", rig, fmt)
        pos = fmt.positions(x.astype(np.float64))
        f0, f1 = truth["span"]
        act, oth = ("Left", "Right") if truth["side"] == "left" else ("Right", "Left")
        lift = pos[f0:f1, sk.index(f"{act}Wrist"), 1].max() - pos[f0, sk.index(f"{act}Wrist"), 1]
        still = pos[f0:f1, sk.index(f"{oth}Wrist"), 1].max() - pos[f0, sk.index(f"{oth}Wrist"), 1]
        assert lift > 0.25 and still < 0.05
    for name, sign in (("point_left", 1.0), ("point_right", -1.0)):
        x, truth = sd.make_gesture_clip(0, 3, name, rig, fmt)
        pos = fmt.positions(x.astype(np.float64))
        mid = sum(truth["span"]) // 2
        side = "Left" if sign > 0 else "Right"
        # the pointing hand is far out to that side, at about shoulder height
        reach = sign * (pos[mid, sk.index(f"{side}Hand"), 0] - pos[mid, sk.index(f"{side}Shoulder"), 0])
        assert reach > 0.45
        assert abs(pos[mid, sk.index(f"{side}Hand"), 1] - pos[mid, sk.index(f"{side}Shoulder"), 1]) < 0.2
    x, truth = sd.make_gesture_clip(0, 11, "raise_both_hands", rig, fmt)
    pos = fmt.positions(x.astype(np.float64))
    mid = sum(truth["span"]) // 2
    assert pos[mid, sk.index("LeftHand"), 1] > pos[mid, sk.index("Head"), 1]
    assert pos[mid, sk.index("RightHand"), 1] > pos[mid, sk.index("Head"), 1]


def test_gesture_clips_deterministic_and_within_limits(fmt, rig) -> None:
    lim = rig.limits()
    for i, name in enumerate(sd.GESTURES):
        x, truth = sd.make_gesture_clip(5, i, name, rig, fmt)
        y, _ = sd.make_gesture_clip(5, i, name, rig, fmt)
        np.testing.assert_array_equal(x, y)
        z, _ = sd.make_gesture_clip(6, i, name, rig, fmt)
        assert not np.allclose(x, z)
        ang = sd.vectors_to_angles(rig, x, fmt)
        assert np.all(ang >= lim[None, :, :, 0] - 1e-4) and np.all(ang <= lim[None, :, :, 1] + 1e-4), name
        assert np.abs(np.diff(x, axis=0)).max() < 0.25, name
        assert truth["label"] == name and 0 <= truth["span"][0] < truth["span"][1] <= 150


def test_text_datamodule_on_corpus(text_corpus) -> None:
    pytest.importorskip("lightning")
    from proact.data.datamodule import TextMotionDataModule

    dm = TextMotionDataModule(text_corpus, batch_size=16, seed=0)
    b = next(iter(dm.train_dataloader()))
    assert b["motion"].shape == (16, 60, 78) and b["audio"].shape == (16, 60, 362)
    assert all(isinstance(c, str) and c for c in b["caption"])
    assert int(b["prefix_len"].min()) >= 0 and int(b["prefix_len"].max()) <= 30
