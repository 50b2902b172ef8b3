"""Hydra config tree: every stage/group composes; every experiment runs in fast-dev mode."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from proact.train import CONFIG_DIR, train
from proact.training.checkpoint import load_model
from proact.training.fixtures import compose_train, write_tiny_corpus

EXPERIMENTS = sorted(p.stem for p in (CONFIG_DIR / "experiment").glob("*.yaml"))
CPU_RECIPES = {"backbone": (1200, "bf16-mixed"), "controlnet": (800, "bf16-mixed")}
STAGES = {"backbone": "BackboneModule", "controlnet": "ControlNetModule", "joint": "JointModule",
          "diffusion": "DiffusionModule"}


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data")
    write_tiny_corpus(root / "synthdyad", "audio", n_train=8, n_val=2, seed=0)
    write_tiny_corpus(root / "synthdyad_text", "text", n_train=6, n_val=3, seed=1)
    return root


def _fast(data_dir: Path) -> list[str]:
    return ["debug=fast_dev", f"paths.data_dir={data_dir}", "threads=1", "prepare_missing_data=false",
            "trainer.max_steps=2", "trainer.val_check_interval=2"]


@pytest.fixture(scope="module")
def backbone(data_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("backbone")
    train(compose_train(_fast(data_dir), out))
    return out / "model.pt"


def test_config_dir_is_the_repo_configs_folder():
    assert CONFIG_DIR == Path(__file__).resolve().parents[1] / "configs"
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
    assert (net.cfg.depth, net.cfg.width, net.cfg.heads, net.cfg.motion_dim) == (6, 1280, 8, 78)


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
    assert cfg.model.audio_dropout == 0.2 and cfg.model.gaussian_audio_prob == 0.3
    assert Path(cfg.data.root).parts[-2:] == ("data", "synthdyad") and cfg.prepare_missing_data
    assert cfg.trainer.accelerator == "cpu" and cfg.trainer.max_steps == 1200
    assert cfg.model.flow_loss.smooth_weight == 1.0 and cfg.model.flow_loss.smooth_space == "v"
    assert cfg.callbacks.last_checkpoint.save_last and cfg.auto_resume and cfg.export
