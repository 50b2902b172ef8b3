"""Hydra config tree: every stage/group composes; every experiment runs in fast-dev mode."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from omegaconf import OmegaConf

from proact.train import CONFIG_DIR, train
from proact.training.checkpoint import load_model
from proact.training.fixtures import compose_train, write_tiny_data_dir

EXPERIMENTS = sorted(p.stem for p in (CONFIG_DIR / "experiment").glob("*.yaml"))
CPU_RECIPES = {"backbone": (3600, "bf16-mixed"), "controlnet": (800, "bf16-mixed")}
STAGES = {
    "backbone": "BackboneModule",
    "controlnet": "ControlNetModule",
    "joint": "JointModule",
    "diffusion": "DiffusionModule",
}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    return write_tiny_data_dir(tmp_path_factory.mktemp("data"), audio=(8, 2), text=(6, 3))


def _fast(data_dir: Path) -> list[str]:
    return [
        "debug=fast_dev",
        f"paths.data_dir={data_dir}",
        "threads=1",
        "prepare_missing_data=false",
        "trainer.max_steps=2",
        "trainer.val_check_interval=2",
    ]


@pytest.fixture(scope="module")
def backbone(data_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("backbone")
    train(compose_train(_fast(data_dir), out))
    return out / "model.pt"


def test_config_dir_is_the_repo_configs_folder():
    assert CONFIG_DIR == Path(__file__).resolve().parents[2] / "configs"
    assert (CONFIG_DIR / "train.yaml").exists()


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_stage_composes_to_its_module(stage, tmp_path):
    cfg = compose_train([f"stage={stage}"], tmp_path)
    assert cfg.stage == stage
    assert cfg.model._target_ == f"proact.training.modules.{STAGES[stage]}"
    assert cfg.trainer.accelerator == "cpu"
    # the flow stages' CPU recipe uses bf16 autocast and its own step count (configs/stage/*.yaml)
    recipe = CPU_RECIPES.get(stage, (400, "32-true"))
    assert (cfg.trainer.max_steps, cfg.trainer.precision) == recipe
    assert "csv" in cfg.logger and cfg.callbacks.last_checkpoint.save_last is True


def test_cpu_recipe_is_overridable_and_ignored_by_the_gpu_trainer(tmp_path):
    cfg = compose_train(["trainer.max_steps=7", "trainer.precision=32-true"], tmp_path)
    assert (cfg.trainer.max_steps, cfg.trainer.precision) == (7, "32-true")
    gpu = compose_train(["trainer=gpu"], tmp_path)
    assert (gpu.trainer.max_steps, gpu.trainer.precision) == (500000, "bf16-mixed")


def test_trainer_and_logger_groups(tmp_path):
    gpu = compose_train(["trainer=gpu"], tmp_path)
    assert gpu.trainer.accelerator == "gpu" and gpu.trainer.precision == "bf16-mixed"
    ddp = compose_train(["trainer=ddp", "trainer.devices=4", "trainer.num_nodes=2"], tmp_path)
    assert ddp.trainer.strategy == "ddp" and ddp.trainer.devices == 4 and ddp.trainer.num_nodes == 2
    fp16 = compose_train(["trainer=gpu", "trainer.precision=16-mixed"], tmp_path)
    assert fp16.trainer.precision == "16-mixed"
    wb = compose_train(["logger=wandb"], tmp_path)
    assert wb.logger.wandb._target_ == "proact.training.loggers.wandb_logger" and "csv" in wb.logger


def test_command_line_beats_stage_defaults(tmp_path):
    cfg = compose_train(["stage=backbone", "model=backbone_paper"], tmp_path)
    assert cfg.model.net.preset == "paper" and cfg.model.optimizer.lr == pytest.approx(1e-4)
    cfg = compose_train(["experiment=backbone_paper_gpu", "trainer=cpu"], tmp_path)
    assert cfg.trainer.accelerator == "cpu" and cfg.model.net.preset == "paper" and cfg.data.window == 150


def test_paper_preset_builds_the_paper_architecture():
    from proact.training.nets import build_dit

    with torch.device("meta"):
        net = build_dit("paper", motion_dim=78)
        wide = build_dit("w1280", motion_dim=78)
    # issue 28: `paper` is the released model's size (6 x 512); the 6 x 1280 reading is `w1280`
    assert (net.cfg.depth, net.cfg.width, net.cfg.heads, net.cfg.motion_dim) == (6, 512, 8, 78)
    assert (wide.cfg.depth, wide.cfg.width, wide.cfg.heads) == (6, 1280, 8)


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_runs_in_fast_dev(experiment, data_dir, backbone, tmp_path):
    over = [f"experiment={experiment}", *_fast(data_dir)]
    cfg = compose_train(over, tmp_path)
    if cfg.stage == "controlnet":
        over.append(f"backbone_ckpt={backbone}")
    if cfg.trainer.accelerator == "gpu" and not torch.cuda.is_available():
        over += ["trainer.accelerator=cpu"]  # keeps the experiment's bf16-mixed precision
    res = train(compose_train(over, tmp_path))
    assert res["global_step"] == 2 and res["stage"] == cfg.stage
    assert (tmp_path / "results.json").exists()
    model = load_model(tmp_path / "model.pt", expect_stage=cfg.stage)
    assert model.config["preset"] == "tiny"
    if cfg.stage == "controlnet":  # the frozen base is bit-identical to the backbone it came from
        base = load_model(backbone)
        for k, v in base.net.state_dict().items():
            torch.testing.assert_close(model.net.base.state_dict()[k], v, rtol=0, atol=0)


def test_no_arguments_is_the_small_cpu_backbone_on_synthdyad(tmp_path):
    cfg = compose_train([], tmp_path)
    assert cfg.stage == "backbone" and cfg.model.net.preset == "small"
    # issue 29's CPU recipe (configs/model/backbone_small.yaml); model=backbone_paper keeps the paper's
    assert cfg.model.audio_dropout == 0.1 and cfg.model.gaussian_audio_prob == 0.1
    assert cfg.model.net.overrides.audio_kernel == 31 and cfg.model.ema_decay == 0.999
    assert Path(cfg.data.root).parts[-2:] == ("data", "synthdyad") and cfg.prepare_missing_data
    assert cfg.trainer.accelerator == "cpu" and cfg.trainer.max_steps == 3600
    assert cfg.model.flow_loss.smooth_weight == 1.0 and cfg.model.flow_loss.smooth_space == "v"
    assert cfg.callbacks.last_checkpoint.save_last and cfg.auto_resume and cfg.export


def test_the_paper_backbone_keeps_its_preset_size_not_the_cpu_recipe(tmp_path):
    from proact.motion.dit import PRESETS

    cfg = compose_train(["model=backbone_paper"], tmp_path)
    assert cfg.model.net.preset == "paper"
    # backbone_small's 31-frame audio conv (the CPU recipe) must not leak into the released size
    assert cfg.model.net.overrides.audio_kernel == PRESETS["paper"]["audio_kernel"]
    assert cfg.model.ema_decay == 0.0 and cfg.model.audio_dropout == 0.2


def _resolved(overrides: list[str], out: Path):
    from proact.training.resolvers import resolve_config
    from proact.training.shrink import apply_shrink

    cfg = compose_train(overrides, out)
    apply_shrink(cfg)
    return resolve_config(cfg)


def _planted_corpus(root: Path, manifest: str) -> Path:
    """A data_dir whose corpora hold only a manifest: all that resolving the config reads."""
    for name in ("synthdyad", "synthdyad_text"):
        (root / name).mkdir(parents=True)
        (root / name / "manifest.json").write_text(manifest)
    return root


@pytest.mark.parametrize(
    "stage,dim_of",
    [
        ("backbone", lambda n: n.motion_dim),
        ("diffusion", lambda n: n.motion_dim),
        ("fgd_ae", lambda n: n.motion_dim),
        ("retrieval", lambda n: n.motion_dim),
        ("joint", lambda n: n.base.motion_dim),
    ],
)
def test_model_dims_come_from_the_corpus_manifest(stage, dim_of, tmp_path):
    fmt = {"kind": "g1", "name": "planted", "dim": 29}
    data = _planted_corpus(tmp_path / "data", json.dumps({"motion_format": fmt, "feature_dim": 181}))
    cfg = _resolved([f"stage={stage}", f"paths.data_dir={data}"], tmp_path)
    assert dim_of(cfg.model.net) == 29
    if stage in ("backbone", "diffusion"):
        assert cfg.model.net.audio_dim == 362  # the config's own value, not the corpus'
    # a manifest's own motion_dim wins over its format's dim (proact.training.data.corpus_dims)
    other = _planted_corpus(tmp_path / "other", json.dumps({"motion_format": fmt, "motion_dim": 31}))
    assert dim_of(_resolved([f"stage={stage}", f"paths.data_dir={other}"], tmp_path).model.net) == 31


def test_a_broken_manifest_or_data_info_key_is_a_typed_error(tmp_path):
    from proact.errors import ConfigError, DataError

    data = _planted_corpus(tmp_path / "data", "{not json")
    with pytest.raises(DataError, match=r"synthdyad/manifest.json.*not valid JSON"):
        _resolved([f"paths.data_dir={data}"], tmp_path)
    good = _planted_corpus(tmp_path / "good", json.dumps({"motion_format": {"dim": 5}}))
    with pytest.raises(ConfigError, match=r"data_info:nope.*motion_dim, audio_dim, motion_format"):
        _resolved([f"paths.data_dir={good}", "model.net.motion_dim=${data_info:nope}"], tmp_path)


def test_total_steps_follow_the_trainer_unless_set(data_dir, tmp_path):
    assert _resolved(_fast(data_dir) + ["trainer.max_steps=7"], tmp_path).model.total_steps == 7
    assert _resolved(["trainer=gpu", f"paths.data_dir={data_dir}"], tmp_path).model.total_steps == 500000
    assert _resolved(_fast(data_dir) + ["model.total_steps=3"], tmp_path).model.total_steps == 3


def test_controlnet_base_and_format_are_read_from_the_backbone_and_the_data(data_dir, backbone, tmp_path):
    from proact.training.nets import backbone_net_config

    cfg = _resolved(_fast(data_dir) + ["stage=controlnet", f"backbone_ckpt={backbone}"], tmp_path)
    base = OmegaConf.to_container(cfg.model.net.base)
    assert base == backbone_net_config(str(backbone))
    assert base["preset"] == "tiny" and base["overrides"]["width"] == 32  # the fast-dev backbone's
    manifest = json.loads((data_dir / "synthdyad_text" / "manifest.json").read_text())
    assert OmegaConf.to_container(cfg.model.net.expect_motion_format) == manifest["motion_format"]


def test_fast_dev_shrinks_every_dit_and_batch_size_wherever_the_stage_keeps_them(tmp_path):
    from proact.training.shrink import apply_shrink

    def shrunk(overrides: list[str]):
        cfg = compose_train(overrides, tmp_path)
        apply_shrink(cfg)
        return cfg

    joint = shrunk(["stage=joint", "debug=fast_dev"])
    assert joint.model.net.base.preset == "tiny" and joint.model.net.base.overrides.width == 32
    assert (joint.data.audio.batch_size, joint.data.text.batch_size) == (4, 4)
    gpu = shrunk(["experiment=backbone_paper_gpu", "debug=fast_dev"])
    assert gpu.model.net.preset == "tiny" and (gpu.data.batch_size, gpu.data.num_workers) == (4, 0)
    assert shrunk(["experiment=controlnet_small", "debug=fast_dev"]).model.net.expect_preset == "tiny"
    assert shrunk(["stage=fgd_ae", "debug=fast_dev"]).model.net.preset == "ae32"  # not a DiT: no overrides
    plain = shrunk(["stage=joint"])
    assert plain.model.net.base.preset == "small" and plain.data.audio.batch_size == 32
