"""model.pt export/load: weights-only loading, rebuilt network, clear errors on mismatches."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from proact.errors import CheckpointError
from proact.motion.representation import MotionFormat
from proact.motion.skeleton import seg51_skeleton, synthetic_skeleton
from proact.training.checkpoint import (
    check_compatible,
    load_model,
    make_export,
    read_export,
    save_export,
)
from proact.training.nets import build_dit

TINY = {"width": 32, "depth": 1, "heads": 2, "mlp_ratio": 2.0}


def _export(fmt: MotionFormat, preset: str = "tiny", seed: int = 0) -> tuple[dict, torch.nn.Module]:
    torch.manual_seed(seed)
    net_cfg = {
        "_target_": "proact.training.nets.build_dit",
        "preset": preset,
        "motion_dim": fmt.dim,
        "audio_dim": 362,
        "overrides": TINY,
    }
    net = build_dit(preset, fmt.dim, 362, TINY)
    # AdaLN-Zero starts as the zero function: perturb so the equality check means something
    for p in net.parameters():
        p.data.add_(0.05 * torch.randn_like(p))
    stats = {"motion_mean": np.zeros(fmt.dim), "motion_std": np.ones(fmt.dim)}
    config = {"stage": "backbone", "preset": preset, "net": net_cfg, "dit": net.cfg.to_dict()}
    return make_export(net.state_dict(), config, fmt.to_dict(), stats, meta={"global_step": 7}), net


@pytest.fixture(scope="module")
def fmt() -> MotionFormat:
    return MotionFormat(synthetic_skeleton(), name="synthdyad")


def test_export_is_weights_only_and_reloads_same_network(tmp_path, fmt):
    export, net = _export(fmt)
    path = save_export(tmp_path / "model.pt", export)
    raw = torch.load(path, map_location="cpu", weights_only=True)
    assert raw["config"]["preset"] == "tiny" and raw["meta"]["global_step"] == 7
    assert isinstance(raw["stats"]["motion_std"], torch.Tensor)
    assert raw["motion_format"]["joint_names"] == list(fmt.skeleton.names)

    loaded = load_model(path, expect_preset="tiny", expect_motion_format=fmt, expect_stage="backbone")
    x = torch.randn(2, 12, fmt.dim)
    t = torch.rand(2)
    audio = torch.randn(2, 12, 362)
    net.eval()
    with torch.no_grad():
        ref = net(x, t, audio)
        out = loaded.net(x, t, audio)
    assert ref.abs().max() > 0  # not the zero function
    torch.testing.assert_close(out, ref)


def test_checkpoint_rebuilds_its_architecture_after_a_preset_changes(tmp_path, fmt, monkeypatch):
    from proact.motion import dit as dit_mod

    torch.manual_seed(0)
    net = build_dit("tiny", fmt.dim, 362)  # the preset as it is today, no overrides
    net_cfg = {
        "_target_": "proact.training.nets.build_dit",
        "preset": "tiny",
        "motion_dim": fmt.dim,
        "audio_dim": 362,
        "overrides": {},
    }
    config = {"stage": "backbone", "preset": "tiny", "net": net_cfg, "dit": net.cfg.to_dict()}
    stats = {"motion_mean": np.zeros(fmt.dim), "motion_std": np.ones(fmt.dim)}
    path = save_export(tmp_path / "model.pt", make_export(net.state_dict(), config, fmt.to_dict(), stats))
    # a later version redefines the preset: the stored DiTConfig, not the name, decides
    monkeypatch.setitem(dit_mod.PRESETS, "tiny", {**dit_mod.PRESETS["tiny"], "width": 48})
    assert build_dit("tiny", fmt.dim, 362).cfg.width == 48
    loaded = load_model(path, expect_preset="tiny")
    assert loaded.net.cfg.to_dict() == net.cfg.to_dict()


def test_wrong_preset_is_a_clear_error(tmp_path, fmt):
    export, _ = _export(fmt)
    path = save_export(tmp_path / "model.pt", export)
    with pytest.raises(CheckpointError) as err:
        load_model(path, expect_preset="paper")
    msg = str(err.value)
    assert "'tiny'" in msg and "'paper'" in msg and str(path) in msg


def test_wrong_motion_format_is_a_clear_error(tmp_path, fmt):
    export, _ = _export(fmt)
    path = save_export(tmp_path / "model.pt", export)
    other = MotionFormat(seg51_skeleton(), name="seg51")
    with pytest.raises(CheckpointError, match="motion format 'synthdyad'.*'seg51'"):
        load_model(path, expect_motion_format=other)
    # same skeleton, different name is still a different format
    with pytest.raises(CheckpointError):
        check_compatible(export, expect_motion_format=MotionFormat(synthetic_skeleton(), name="other"))


def test_wrong_stage_is_a_clear_error(tmp_path, fmt):
    export, _ = _export(fmt)
    with pytest.raises(CheckpointError, match="stage 'backbone'.*'controlnet'"):
        check_compatible(export, expect_stage="controlnet")


def test_weights_that_do_not_fit_name_the_key(tmp_path, fmt):
    export, _ = _export(fmt)
    export["config"]["net"]["overrides"] = {**TINY, "width": 64}  # config says 64, weights are 32
    path = save_export(tmp_path / "model.pt", export)
    with pytest.raises(CheckpointError, match="shape mismatches"):
        load_model(path)


def test_foreign_targets_are_refused(tmp_path, fmt):
    export, _ = _export(fmt)
    export["config"]["net"]["_target_"] = "os.system"
    path = save_export(tmp_path / "model.pt", export)
    with pytest.raises(CheckpointError, match="refusing to instantiate 'os.system'"):
        load_model(path)


def test_not_a_proact_file(tmp_path):
    path = tmp_path / "x.pt"
    torch.save({"weights": torch.zeros(3)}, path)
    with pytest.raises(CheckpointError, match="not a proact model"):
        read_export(path)
    with pytest.raises(CheckpointError, match="does not exist"):
        read_export(tmp_path / "missing.pt")
    bad = tmp_path / "pickled.pt"
    torch.save({"obj": object.__new__(MotionFormat)}, bad)  # arbitrary object: not weights-only
    with pytest.raises(CheckpointError, match="weights_only"):
        read_export(bad)


def test_lightning_style_checkpoint_reads_as_export(tmp_path, fmt):
    export, net = _export(fmt)
    ckpt = {
        "state_dict": {f"net.{k}": v for k, v in export["state_dict"].items()},
        "global_step": 11,
        "epoch": 1,
        "proact_export": {k: export[k] for k in ("config", "motion_format", "stats")},
    }
    path = tmp_path / "last.ckpt"
    torch.save(ckpt, path)
    loaded = load_model(path, expect_preset="tiny", expect_motion_format=fmt)
    assert loaded.meta["global_step"] == 11
    for k, v in net.state_dict().items():
        torch.testing.assert_close(loaded.net.state_dict()[k], v)


def _weight_byte_offset(path) -> int:
    """Offset in the file of the middle byte of the largest stored tensor (torch zips are
    uncompressed, so the record's bytes are the tensor's bytes)."""
    import zipfile

    with zipfile.ZipFile(path) as z:
        rec = max((i for i in z.infolist() if "/data/" in i.filename), key=lambda i: i.file_size)
    raw = path.read_bytes()
    name_len, extra_len = (
        int.from_bytes(raw[rec.header_offset + 26 : rec.header_offset + 28], "little"),
        int.from_bytes(raw[rec.header_offset + 28 : rec.header_offset + 30], "little"),
    )
    return rec.header_offset + 30 + name_len + extra_len + rec.file_size // 2


def test_export_carries_a_hash_and_one_flipped_weight_byte_is_refused(tmp_path, fmt):
    from proact.training.checkpoint import weights_sha256

    export, _ = _export(fmt)
    path = save_export(tmp_path / "model.pt", export)
    raw = torch.load(path, map_location="cpu", weights_only=True)
    assert raw["sha256"] == weights_sha256(export) and len(raw["sha256"]) == 64
    read_export(path)  # verifies
    data = bytearray(path.read_bytes())
    off = _weight_byte_offset(path)
    data[off] ^= 0x01
    bad = tmp_path / "flipped.pt"
    bad.write_bytes(bytes(data))
    # torch itself loads the damaged file without complaint: only the hash notices
    damaged = torch.load(bad, map_location="cpu", weights_only=True)
    assert any(not torch.equal(damaged["state_dict"][k], v) for k, v in raw["state_dict"].items())
    with pytest.raises(CheckpointError, match=r"flipped\.pt: checkpoint is corrupt or was modified"):
        read_export(bad)
    with pytest.raises(CheckpointError, match="corrupt or was modified"):
        load_model(bad)


def test_empty_and_pickled_files_say_so_without_torch_advice(tmp_path):
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    with pytest.raises(CheckpointError, match=r"empty\.pt: empty file \(0 bytes\)"):
        read_export(empty)
    bad = tmp_path / "pickled.pt"
    torch.save({"obj": object.__new__(MotionFormat)}, bad)
    with pytest.raises(CheckpointError) as err:
        read_export(bad)
    msg = str(err.value)
    assert "proact.motion.representation.MotionFormat" in msg
    assert "False" not in msg and "add_safe_globals" not in msg
    cut = tmp_path / "truncated.pt"
    cut.write_bytes(bad.read_bytes()[:100])
    with pytest.raises(
        CheckpointError, match=r"truncated\.pt: corrupt or truncated checkpoint \(100 bytes\)"
    ):
        read_export(cut)


def test_pre_hash_exports_load_with_a_warning(tmp_path, fmt, caplog):
    export, net = _export(fmt)
    old = tmp_path / "old_model.pt"
    torch.save(export, old)  # as save_export wrote them before hashes: no "sha256"
    with caplog.at_level("WARNING", logger="proact.training.checkpoint"):
        loaded = load_model(old, expect_preset="tiny")
    assert any("no sha256" in r.getMessage() and "old_model.pt" in r.getMessage() for r in caplog.records)
    for k, v in net.state_dict().items():
        torch.testing.assert_close(loaded.net.state_dict()[k], v)
