"""Building the Lightning callbacks and loggers of a run from their config groups."""

from __future__ import annotations

import logging
from typing import Any


def instantiate_group(node: Any) -> list:
    """Every entry of a config group (``callbacks``, ``logger``) that has a ``_target_``,
    built in the config's order; entries set to null are switched off."""
    from hydra.utils import instantiate

    out: list = []
    if node is None:
        return out
    for _, sub in node.items():
        if sub is not None and "_target_" in sub:
            out.append(instantiate(sub))
    return out


def route_lightning_logs() -> None:
    """When Hydra has set up logging, send Lightning's records through it only: Lightning's
    own stream handlers would print each line a second time."""
    if not logging.getLogger().handlers:
        return
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        lg = logging.getLogger(name)
        for h in list(lg.handlers):
            if type(h) is logging.StreamHandler:
                lg.removeHandler(h)
        lg.propagate = True
