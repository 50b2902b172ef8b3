"""``debug=fast_dev``'s shrink: a tiny network and small batches for any stage or experiment.

The debug config is one file applied on top of every stage, and the stages nest their DiT
differently (``model.net`` for the backbone, ``model.net.base`` for the joint baseline, a
checkpoint's architecture for the ControlNet) and their batch sizes too (``data`` or
``data.audio`` / ``data.text``). So the shrink is applied where the config has the fields,
rather than spelled out once per stage in the debug config.
"""

from __future__ import annotations

from typing import Any


def _visit(node: Any, shrink: Any, in_data: bool) -> None:
    from omegaconf import DictConfig, open_dict

    if not isinstance(node, DictConfig):
        return
    with open_dict(node):
        if not in_data and "preset" in node and "overrides" in node:
            if shrink.get("preset"):
                node.preset = shrink.preset
            if shrink.get("overrides"):
                node.overrides = dict(shrink.overrides)
        if not in_data and node.get("expect_preset") and shrink.get("preset"):
            node.expect_preset = shrink.preset  # the debug backbone is the shrunk one
        if in_data and "batch_size" in node and shrink.get("batch_size"):
            node.batch_size = int(shrink.batch_size)
        if in_data and "num_workers" in node and shrink.get("num_workers") is not None:
            node.num_workers = int(shrink.num_workers)
    for k in list(node.keys()):
        child = node._get_node(k)
        # interpolations (dims and the ControlNet base read from the data or a checkpoint)
        # are the data's or the backbone's values, never shrunk
        if child is not None and not child._is_interpolation():
            _visit(child, shrink, in_data)


def apply_shrink(cfg: Any) -> None:
    """Force ``cfg.shrink`` ({preset, overrides, batch_size, num_workers}) in place onto every
    DiT preset (a node with ``preset`` and ``overrides``), ``expect_preset`` and data-module
    batch size in ``cfg.model`` / ``cfg.data``; nothing when ``shrink`` is null."""
    shrink = cfg.get("shrink")
    if not shrink:
        return
    _visit(cfg.model, shrink, in_data=False)
    _visit(cfg.data, shrink, in_data=True)
