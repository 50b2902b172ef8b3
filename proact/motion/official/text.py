"""The caption tokens the released ControlNet reads, as a proact text encoder
(``encode(list[str]) -> (feats (B, L, E), mask (B, L))``).

The release's server (src/server/motion_server.py, ``encode_texts_with_clip``, commit 6b3affcc)
tokenises the planner's intent caption with CLIP ViT-B/32's tokenizer padded to
``max_length=77`` and feeds all 77 last hidden states (E = 512) to the text branch: the padding
tokens' states are not zero, so the branch's all-zero padding rule hides none of them.
:class:`ReleaseCLIPEncoder` does the same (every row kept, the mask all true). proact's
:class:`~proact.motion.text.CLIPEncoder` pads to the longest caption with zeros instead, which
the branch would read as hidden tokens; it is used only where an import records it.

The record (``config.text_encoder`` of an imported ControlNet, from
configs/data_prep/import_official_model.yaml): ``name`` (clip | minilm), ``path`` (hub id or a
local folder), ``max_length``, ``padding`` (``max_length``: the release's rule; ``longest``:
proact's), ``dim`` (the feature size it gives, checked against the checkpoint before loading).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import Tensor

from proact.errors import ConfigError
from proact.motion.text import CLIPEncoder, TextEncoder, build_text_encoder

PADDINGS = ("max_length", "longest")


class ReleaseCLIPEncoder(CLIPEncoder):
    """CLIP text features as the release computes them: every caption padded to ``max_length``
    tokens, all of them returned (the mask is all true)."""

    name = "clip"

    def _run(self, texts: list[str]) -> list[Tensor]:
        tok = self.tokenizer(
            texts, padding="max_length", truncation=True, max_length=self.max_length, return_tensors="pt"
        )
        tok = {k: v.to(self.device) for k, v in tok.items() if k in ("input_ids", "attention_mask")}
        with torch.inference_mode():
            hidden = self.model(**tok).last_hidden_state.float()
        self.calls += 1
        return [hidden[i].cpu().clone() for i in range(hidden.shape[0])]


def build_release_text_encoder(record: Mapping[str, Any], device: str = "cpu") -> TextEncoder:
    """The encoder of an import's ``text_encoder`` record (module docstring).

    Raises:
        ConfigError: an unknown name or padding, or a model that cannot be loaded.
    """
    rec = dict(record)
    name, padding = rec.get("name"), rec.get("padding", "longest")
    if padding not in PADDINGS:
        raise ConfigError(f"text_encoder.padding={padding!r}: expected one of {', '.join(PADDINGS)}")
    if name == "clip" and padding == "max_length":
        kw: dict[str, Any] = {"device": device}
        if rec.get("path"):
            kw["path"] = rec["path"]
        if rec.get("max_length"):
            kw["max_length"] = int(rec["max_length"])
        return ReleaseCLIPEncoder(**kw)
    if padding == "max_length":
        raise ConfigError(
            f"text_encoder.padding=max_length is the release's CLIP rule; {name!r} pads to the longest"
        )
    return build_text_encoder(
        str(name),
        path=rec.get("path"),
        device=device,
        max_length=int(rec["max_length"]) if rec.get("max_length") else None,
    )
