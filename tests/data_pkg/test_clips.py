"""Clip cache layout, its typed errors, and the window data modules."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from proact.data.clips import Clip, ClipDataset, load_stats, read_manifest, write_clips
from proact.errors import ConfigError, DataError, MotionError

D = 78


def _clips(
    n_train: int = 6, n_val: int = 2, n_test: int = 2, seed: int = 0, text: bool = False
) -> list[Clip]:
    rng = np.random.default_rng(seed)
    out = []
    for split, n in (("train", n_train), ("val", n_val), ("test", n_test)):
        for i in range(n):
            caps = [f"{split} caption {i} a", f"{split} caption {i} b"] if text else []
            out.append(
                Clip(
                    f"{split}{i}",
                    split,
                    rng.normal(1.0, 2.0, (150, D)).astype(np.float32),
                    rng.normal(-1.0, 0.5, (150, 181)).astype(np.float32),
                    rng.normal(3.0, 1.5, (150, 181)).astype(np.float32),
                    label="wave" if text else "",
                    captions=caps,
                    meta={"k": i},
                )
            )
    return out


def _write(root: Path, clips: list[Clip], **kw) -> dict:
    return write_clips(root, clips, corpus="unit", motion_format={"kind": "human_expmap", "dim": D}, **kw)


def test_round_trip_and_stats(tmp_path: Path) -> None:
    clips = _clips(text=True)
    _write(tmp_path, clips, shard_size=4)  # several shards per split
    m = read_manifest(tmp_path)
    assert m["splits"]["train"]["n_clips"] == 6 and len(m["splits"]["train"]["shards"]) == 2
    for split in ("train", "val", "test"):
        ds = ClipDataset(tmp_path, split)
        want = [c for c in clips if c.split == split]
        assert len(ds) == len(want)
        for i, c in enumerate(want):
            item = ds[i]
            assert item["clip_id"] == c.clip_id
            np.testing.assert_array_equal(item["motion"], c.motion)
            np.testing.assert_array_equal(item["audio_agent"], c.audio_agent)
            np.testing.assert_array_equal(item["audio_user"], c.audio_user)
            assert item["caption"] == c.captions[0] and item["label"] == "wave" and item["meta"] == {"k": i}
    st = load_stats(tmp_path)
    train = [c for c in clips if c.split == "train"]
    np.testing.assert_allclose(
        st["motion_mean"], np.stack([c.motion for c in train]).reshape(-1, D).mean(0), atol=1e-5
    )
    audio = np.concatenate(
        [np.stack([c.audio_agent for c in train]), np.stack([c.audio_user for c in train])], -1
    )
    np.testing.assert_allclose(st["audio_std"], audio.reshape(-1, 362).std(0), rtol=1e-4)
    assert st["audio_mean"].shape == (362,)


def test_rewrite_with_fewer_clips_leaves_no_stale_shards(tmp_path: Path) -> None:
    _write(tmp_path, _clips(n_train=9), shard_size=3)
    _write(tmp_path, _clips(n_train=3), shard_size=3)
    assert sorted(p.name for p in (tmp_path / "shards").iterdir()) == [
        "test-0000.npz",
        "train-0000.npz",
        "val-0000.npz",
    ]
    assert len(ClipDataset(tmp_path, "train")) == 3


def test_nan_motion_raises_motion_error_naming_the_shard(tmp_path: Path) -> None:
    clips = _clips()
    with pytest.raises(MotionError, match="NaN"):
        bad = _clips()
        bad[0].motion[3, 5] = np.nan
        _write(tmp_path / "w", bad)
    _write(tmp_path, clips)
    shard = tmp_path / "shards" / "train-0000.npz"
    with np.load(shard) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["motion"][2, 10, 0] = np.inf
    np.savez(shard, **arrays)
    with pytest.raises(MotionError) as exc:
        ClipDataset(tmp_path, "train")
    assert "train-0000.npz" in str(exc.value) and "train2" in str(exc.value)


def test_missing_shard_and_manifest_mismatch(tmp_path: Path) -> None:
    _write(tmp_path, _clips())
    (tmp_path / "shards" / "val-0000.npz").unlink()
    with pytest.raises(DataError, match="val-0000.npz.*missing"):
        ClipDataset(tmp_path, "val")
    # a shard holding fewer clips than the manifest says
    with np.load(tmp_path / "shards" / "test-0000.npz") as z:
        arrays = {k: z[k][:1] for k in z.files}
    np.savez(tmp_path / "shards" / "test-0000.npz", **arrays)
    with pytest.raises(DataError, match="manifest mismatch"):
        ClipDataset(tmp_path, "test")
    # wrong motion width in the manifest
    m = json.loads((tmp_path / "manifest.json").read_text())
    m["motion_dim"] = D + 3
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(DataError, match="motion_format dim 78 != motion_dim 81"):
        ClipDataset(tmp_path, "train")
    m["motion_format"]["dim"] = D + 3
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(MotionError, match="manifest mismatch"):
        ClipDataset(tmp_path, "train")
    with pytest.raises(DataError, match="manifest not found"):
        ClipDataset(tmp_path / "nowhere", "train")
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(DataError, match="manifest.json: manifest is not valid JSON"):
        ClipDataset(tmp_path, "train")


def test_write_rejects_bad_clips(tmp_path: Path) -> None:
    clips = _clips()
    clips[1].audio_user = clips[1].audio_user[:100]
    with pytest.raises(DataError, match="audio_user has shape"):
        _write(tmp_path, clips)
    clips = _clips()
    clips[2].clip_id = clips[0].clip_id
    with pytest.raises(DataError, match="duplicate"):
        _write(tmp_path, clips)


# ----------------------------------------------------------------------------- data modules
torch = pytest.importorskip("torch")
pytest.importorskip("lightning")


def test_audio_datamodule_batches(tmp_path: Path) -> None:
    from proact.data.datamodule import AudioMotionDataModule

    clips = _clips(n_train=20)
    _write(tmp_path, clips)
    dm = AudioMotionDataModule(tmp_path, batch_size=8, window=60, prefix_max=30, seed=3, windows_per_clip=3)
    batches = list(dm.train_dataloader())
    assert len(batches) == 60 // 8  # drop_last
    b = batches[0]
    assert b["motion"].shape == (8, 60, D) and b["motion"].dtype == torch.float32
    assert b["audio"].shape == (8, 60, 362)
    assert b["prefix_len"].shape == (8,) and b["prefix_len"].dtype == torch.long
    prefixes = torch.cat([x["prefix_len"] for x in batches])
    assert int(prefixes.min()) >= 0 and int(prefixes.max()) <= 30
    assert len(set(prefixes.tolist())) > 10  # drawn, not constant
    # normalised with the train stats: the windows are close to zero mean / unit std
    allm = torch.cat([x["motion"] for x in batches])
    assert abs(float(allm.mean())) < 0.1 and 0.85 < float(allm.std()) < 1.15
    # each window is the right slice of its clip, normalised
    st = load_stats(tmp_path)
    by_id = {c.clip_id: c for c in clips}
    for i in range(3):
        c, s = by_id[b["clip_id"][i]], int(b["start"][i])
        want = (c.motion[s : s + 60] - st["motion_mean"]) / st["motion_std"]
        np.testing.assert_allclose(b["motion"][i].numpy(), want, rtol=1e-5, atol=1e-5)
        want_a = (np.concatenate([c.audio_agent, c.audio_user], -1)[s : s + 60] - st["audio_mean"]) / st[
            "audio_std"
        ]
        np.testing.assert_allclose(b["audio"][i].numpy(), want_a, rtol=1e-5, atol=1e-5)
    # same seed -> same batches; another seed -> different ones; epochs differ
    again = list(AudioMotionDataModule(tmp_path, batch_size=8, seed=3, windows_per_clip=3).train_dataloader())
    assert all(
        torch.equal(x["motion"], y["motion"]) and torch.equal(x["prefix_len"], y["prefix_len"])
        for x, y in zip(batches, again, strict=True)
    )
    other = next(
        iter(AudioMotionDataModule(tmp_path, batch_size=8, seed=4, windows_per_clip=3).train_dataloader())
    )
    assert not torch.equal(other["motion"], b["motion"])
    epoch2 = next(iter(dm.train_dataloader()))
    assert not torch.equal(epoch2["motion"], b["motion"])
    # validation windows are fixed
    v1 = [x["prefix_len"] for x in dm.val_dataloader()]
    v2 = [x["prefix_len"] for x in dm.val_dataloader()]
    assert all(torch.equal(x, y) for x, y in zip(v1, v2, strict=True))
    assert dm.motion_dim == D


def test_text_datamodule_captions_and_noise(tmp_path: Path) -> None:
    from proact.data.datamodule import TextMotionDataModule

    clips = _clips(n_train=10, text=True)
    _write(tmp_path, clips)
    dm = TextMotionDataModule(tmp_path, batch_size=5, seed=0)
    b = next(iter(dm.train_dataloader()))
    assert len(b["caption"]) == 5 and all(c.startswith("train caption") for c in b["caption"])
    assert b["audio"].shape == (5, 60, 362)
    # noise audio, not the stored features: fresh N(0, 1) in normalised units
    assert abs(float(b["audio"].mean())) < 0.05 and 0.95 < float(b["audio"].std()) < 1.05
    vb = next(iter(dm.val_dataloader()))
    assert all(c.startswith("val caption") for c in vb["caption"])
    drawn = {c for x in dm.train_dataloader() for c in x["caption"]}
    assert any(c.endswith(" b") for c in drawn) and any(c.endswith(" a") for c in drawn)


def test_datamodule_rejects_bad_window(tmp_path: Path) -> None:
    from proact.data.datamodule import AudioMotionDataModule
    from proact.errors import ConfigError

    _write(tmp_path, _clips())
    with pytest.raises(ConfigError, match="window"):
        AudioMotionDataModule(tmp_path, batch_size=8, window=200).setup()
    with pytest.raises(ConfigError, match="prefix_max"):
        AudioMotionDataModule(tmp_path, batch_size=8, window=20, prefix_max=30).setup()


def test_borrowed_stats_must_cover_the_corpus(tmp_path: Path) -> None:
    # a backbone's stats from a corpus where a channel never moves cannot normalise a corpus
    # where it does: the ControlNet stage would train on |z| ~ 1e3 and learn nothing
    from proact.data.datamodule import TextMotionDataModule

    still, moving = tmp_path / "still", tmp_path / "moving"
    clips = _clips()
    for c in clips:
        c.motion[:, 5] = 0.25
    _write(still, clips)
    _write(moving, _clips(seed=1, text=True))
    with pytest.raises(DataError, match=r"moving: normalised with the stats of .*still.*channels \[5\]"):
        TextMotionDataModule(moving, batch_size=4, stats_from=still).setup()
    # the union of both corpora covers it; the corpus' own stats too
    TextMotionDataModule(moving, batch_size=4, stats_from=[str(still), str(moving)]).setup()
    TextMotionDataModule(moving, batch_size=4, stats_from=moving).setup()


def test_missing_or_corrupt_stats(tmp_path: Path) -> None:
    _write(tmp_path, _clips())
    (tmp_path / "stats.npz").write_bytes(b"not an npz")
    with pytest.raises(DataError, match="stats.npz: unreadable stats file"):
        load_stats(tmp_path)
    (tmp_path / "stats.npz").unlink()
    with pytest.raises(DataError, match="stats.npz: stats file not found"):
        load_stats(tmp_path)


def test_stats_floor_matches_normstats(tmp_path: Path) -> None:
    from proact.motion.representation import NormStats

    clips = _clips()
    for c in clips:
        c.motion[:, 7] = 0.25  # a joint channel that never moves
    _write(tmp_path, clips)
    st = load_stats(tmp_path)
    assert st["motion_std"][7] == pytest.approx(1e-3)
    train = np.stack([c.motion for c in clips if c.split == "train"])
    ref = NormStats.from_data(train)
    np.testing.assert_allclose(st["motion_std"], ref.std, rtol=1e-5)
    np.testing.assert_allclose(st["motion_mean"], ref.mean, rtol=1e-5, atol=1e-6)


def test_span_crop_keeps_the_annotated_gesture_in_every_train_window() -> None:
    from proact.data.datamodule import WindowSampler

    spans = [(20, 65), (61, 140), (0, 150), None, (140, 150)]
    kw = dict(
        n_clips=5,
        clip_len=150,
        window=60,
        prefix_max=30,
        n_captions=[1] * 5,
        seed=3,
        train=True,
        windows_per_clip=50,
    )
    got = {i: [] for i in range(5)}
    for i, s, *_ in WindowSampler(**kw, spans=spans):
        got[i].append(s)
        assert 0 <= s <= 90
    assert all(20 - 15 <= s and s + 60 >= 65 for s in got[0]) and min(got[0]) == 5 and max(got[0]) == 20
    assert all(61 <= s <= 80 for s in got[1])  # longer than the window: the window inside it
    assert len(set(got[3])) > 20  # no span: anywhere in the clip
    assert all(s == 90 for s in got[4])  # a span at the clip's end
    free = [s for i, s, *_ in WindowSampler(**kw) if i == 0]
    assert min(free) < 5 or max(free) > 20  # without spans the crop is unconstrained
    with pytest.raises(ConfigError, match="spans"):
        WindowSampler(**kw, spans=spans[:2])


def test_window_sampler_prefix_range() -> None:
    """``prefix_min`` narrows the random clamped prefix to [prefix_min, prefix_max] (issue 29's
    curriculum: the streaming generator always runs with a full prefix); out of range refused."""
    from proact.data.datamodule import WindowSampler

    kw = dict(
        n_clips=4, clip_len=150, window=60, prefix_max=30, n_captions=[1] * 4, seed=1, windows_per_clip=50
    )
    free = {p for _, _, p, *_ in WindowSampler(**kw, train=True)}
    assert free <= set(range(31)) and min(free) < 5 and max(free) > 25
    assert {p for _, _, p, *_ in WindowSampler(**kw, train=True, prefix_min=30)} == {30}
    assert {p for _, _, p, *_ in WindowSampler(**kw, train=False, prefix_min=15)} <= set(range(15, 31))
    with pytest.raises(ConfigError, match="prefix_min"):
        WindowSampler(**kw, train=True, prefix_min=31)
