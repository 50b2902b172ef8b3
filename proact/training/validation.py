"""One validation pass of a run, reduced to its ``val/loss``."""

from __future__ import annotations

from typing import Any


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
