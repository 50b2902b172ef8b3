"""Logger factories referenced from ``configs/logger/*.yaml``."""

from __future__ import annotations

import os
from typing import Any

from proact._lazy import require


def wandb_logger(offline: bool | None = None, **kwargs: Any):
    """A Lightning ``WandbLogger`` that runs offline when no ``WANDB_API_KEY`` is set.

    Offline runs write under ``<save_dir>/wandb`` and can be uploaded later with
    ``wandb sync``; nothing tries to reach the network or prompts for a login.
    """
    require("wandb", "logger=wandb")
    from lightning.pytorch.loggers import WandbLogger

    if offline is None:
        offline = not os.environ.get("WANDB_API_KEY")
    if offline:
        os.environ.setdefault("WANDB_MODE", "offline")
    return WandbLogger(offline=bool(offline), **kwargs)
