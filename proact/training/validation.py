"""One validation pass of a run, reduced to its ``val/loss``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from proact.errors import CheckpointError


def val_loss(outputs: Any) -> float | None:
    """``val/loss`` of ``trainer.validate``'s output list (the first dataloader that logs it)."""
    for d in outputs or []:
        if "val/loss" in d:
            return float(d["val/loss"])
    return None


def validation_loss(trainer: Any, module: Any, datamodule: Any, ckpt_path: str | None = None) -> float | None:
    """Run the validation loop (on ``ckpt_path``'s weights when given) and return its
    ``val/loss``; ``None`` when the trainer validates on no batches."""
    if trainer.limit_val_batches == 0:
        return None
    return val_loss(trainer.validate(module, datamodule=datamodule, ckpt_path=ckpt_path, verbose=False))


def run_val_loss(
    run_dir: str | Path, batch_size: int, limit_val_batches: int | float = 1.0, ckpt: str | Path | None = None
) -> float:
    """``val/loss`` of a finished run's weights measured again in this one process, on the
    run's own validation data with ``batch_size`` windows per batch.

    The validation noise is seeded per batch index, so the same ``batch_size`` gives every
    run the same windows with the same noise: this is how runs with different per-rank
    batch sizes (1 process with batch 2b vs 2 DDP processes with b each) are compared on
    one fixed evaluation set. Reads ``config.yaml`` and ``checkpoints/last.ckpt`` (or
    ``ckpt``) of ``run_dir``.
    """
    import lightning as L
    import torch
    from hydra.utils import instantiate
    from omegaconf import OmegaConf, open_dict

    run_dir = Path(run_dir)
    ckpt_path = Path(ckpt) if ckpt is not None else run_dir / "checkpoints" / "last.ckpt"
    for p in (run_dir / "config.yaml", ckpt_path):
        if not p.exists():
            raise CheckpointError(f"{p}: missing; run_val_loss needs a finished run folder")
    cfg = OmegaConf.load(run_dir / "config.yaml")
    with open_dict(cfg):
        cfg.data.batch_size = int(batch_size)
    datamodule = instantiate(cfg.data)
    module = instantiate(cfg.model)
    state = torch.load(ckpt_path, map_location="cpu", weights_only=False)
    module.load_state_dict(state["state_dict"])
    trainer = L.Trainer(
        accelerator="cpu",
        devices=1,
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        limit_val_batches=limit_val_batches,
        enable_checkpointing=False,
    )
    loss = val_loss(trainer.validate(module, datamodule=datamodule, verbose=False))
    if loss is None:
        raise CheckpointError(f"{run_dir}: the validation of its weights logged no val/loss")
    return loss
