"""The authors' checkpoint files (ProActRobot/ProAct-Official, commit 6b3affcc) -> proact weights.

Their trainer (src/motion/Gesture_trainer.py) saves
``{"epoch", "model_state_dict", "optimizer_state_dict", "scheduler_state_dict"}`` where
``model_state_dict`` is ``DDP(Gesture_Diffusion_double(model)).state_dict()``: network keys
``module.model.<name>`` (``_orig_mod.`` inside them after ``torch.compile``) beside the
diffusion wrapper's schedule buffers (``module.betas``, ...). The ControlNet's network has
``base_dit.``, ``control_net.`` and ``text_encoder.`` parts. This module maps those names onto
:mod:`proact.motion.official` (whose layout is proact's own), and refuses, with every key
named, a file whose keys or shapes do not fit.

Dropped on purpose, and listed in the import report: the schedule buffers; each block's
``norm1_object`` (built but never used by the release's forward); the attention's stored
sinusoid table ``positional_encoding.pe`` (recomputed); ``motion_decoder.*`` (the same tensor
as ``final_layer.output.*``, checked equal); and the ControlNet copy's embedders, encoders
and nulls (``control_net.{diffusion_embedding, audio_encoder, motion_encoder, ...}``), which
the release's ControlNet forward never reads (it takes them from ``base_dit``).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from proact.core.export import (  # the weights-only load, the key check
    _torch_load,
    check_state_dict,
    list_keys,
)
from proact.errors import CheckpointError

SCHEDULE_BUFFERS = frozenset(
    {
        "betas",
        "alphas",
        "alphas_cumprod",
        "alphas_cumprod_prev",
        "sqrt_alphas_cumprod",
        "sqrt_one_minus_alphas_cumprod",
        "posterior_variance",
        "lvlb_weights",
    }
)
_B = r"blocks\.(\d+)\."
_ATT = _B + r"attn\.module\.attention\."
_CONV = _B + r"big_conv\.module\.sequential\."
_WB = r"(weight|bias)"
# (their name relative to the audio model, ours, squeeze a trailing kernel dimension of 1)
BLOCK_RULES: list[tuple[str, str, bool]] = [
    (_B + r"adaLN_modulation\.1\." + _WB, r"blocks.\1.mod_norm.\2", False),
    (_B + r"adaLN_modulation\.2\." + _WB, r"blocks.\1.mod.\2", False),
    (_B + r"attn\.module\.layer_norm\." + _WB, r"blocks.\1.attn.norm.\2", False),
    (_ATT + r"query_proj\.linear\." + _WB, r"blocks.\1.attn.q.\2", False),
    (_ATT + r"key_proj\.linear\." + _WB, r"blocks.\1.attn.k.\2", False),
    (_ATT + r"value_proj\.linear\." + _WB, r"blocks.\1.attn.v.\2", False),
    (_ATT + r"pos_proj\.linear\.weight", r"blocks.\1.attn.pos.weight", False),
    (_ATT + r"out_proj\.linear\." + _WB, r"blocks.\1.attn.out.\2", False),
    (_ATT + r"(u_bias|v_bias)", r"blocks.\1.attn.\2", False),
    (_CONV + r"0\." + _WB, r"blocks.\1.conv.norm.\2", False),
    (_CONV + r"2\.conv\." + _WB, r"blocks.\1.conv.expand.\2", True),
    (_CONV + r"4\.conv\.weight", r"blocks.\1.conv.depthwise.weight", False),
    (
        _CONV + r"5\.(weight|bias|running_mean|running_var|num_batches_tracked)",
        r"blocks.\1.conv.bn.\2",
        False,
    ),
    (_CONV + r"7\.conv\." + _WB, r"blocks.\1.conv.project.\2", True),
    (_B + r"mlp\.(fc1|fc2)\." + _WB, r"blocks.\1.\2.\3", False),
]
FINAL_RULES: list[tuple[str, str, bool]] = [
    (r"final_layer\.adaLN_modulation\.1\." + _WB, r"final.mod.\1", False),
    (r"final_layer\.output\.net\.1\." + _WB, r"final.out.\1", True),
]
STEM_RULES: list[tuple[str, str, bool]] = [
    (r"diffusion_embedding\.projection1\." + _WB, r"time_embed.fc1.\1", False),
    (r"diffusion_embedding\.projection2\." + _WB, r"time_embed.fc2.\1", False),
    (r"audio_encoder\.audio_encoder\." + _WB, r"audio_in.\1", False),
    (r"object_start_frame_cond_a", "user_start", False),
    (r"subject_wav_feature_null", "null_agent", False),
    (r"object_wav_feature_null", "null_user", False),
    (r"state_feature_embeddings", "state_embed", False),
    (r"motion_encoder\.net\.1\." + _WB, r"motion_in.\1", False),
]
UNUSED_IN_BLOCKS = (_B + r"norm1_object\." + _WB, _B + r"attn\.module\.positional_encoding\.pe")
TEXT_RULES: list[tuple[str, str, bool]] = [
    (r"text_encoder\.text_proj\.0\." + _WB, r"text.proj.\1", False),
    (r"text_encoder\.text_proj\.2\." + _WB, r"text.proj_norm.\1", False),
    (r"text_encoder\.(token_pos|time_queries)\.weight", r"text.\1.weight", False),
    (r"text_encoder\.decoder\.(.+)", r"text.decoder.\1", False),
    (r"text_encoder\.text_gain", "text.gain", False),
    (r"(res_scales|w_text|w_audio)", r"\1", False),
]


def _prefixed(rules, theirs: str, ours: str):
    return [(theirs + pat, ours + rep, sq) for pat, rep, sq in rules]


def rules_for(controlnet: bool) -> tuple[list[tuple[str, str, bool]], list[str], dict[str, str]]:
    """(rename rules, dropped-key patterns, duplicate -> original) for either network."""
    audio = STEM_RULES + BLOCK_RULES + FINAL_RULES
    dup = {r"motion_decoder\.net\.1\.": r"final_layer.output.net.1."}
    if not controlnet:
        return audio, list(UNUSED_IN_BLOCKS), dup
    rules = (
        _prefixed(audio, r"base_dit\.", "base.")
        + _prefixed(BLOCK_RULES, r"control_net\.", "control_")
        + [
            (r"control_net\.final_layer\.adaLN_modulation\.1\." + _WB, r"control_final.mod.\1", False),
            (r"control_net\.final_layer\.output\.net\.1\." + _WB, r"control_final.out.\1", True),
        ]
        + TEXT_RULES
    )
    unused = (
        [r"base_dit\." + p for p in UNUSED_IN_BLOCKS]
        + [r"control_net\." + p for p in UNUSED_IN_BLOCKS]
        + [r"control_net\." + pat for pat, _, _ in STEM_RULES]
    )
    dup = {
        r"base_dit\.motion_decoder\.net\.1\.": "base_dit.final_layer.output.net.1.",
        r"control_net\.motion_decoder\.net\.1\.": "control_net.final_layer.output.net.1.",
    }
    return rules, unused, dup


@dataclass
class Converted:
    """Weights renamed to proact's layout, where each came from, and what was left out."""

    state: dict[str, Tensor]
    origin: dict[str, str]
    dropped: list[str] = field(default_factory=list)
    epoch: int | None = None


def network_state(blob: Any, source: str) -> tuple[dict[str, Tensor], list[str], int | None]:
    """The network's tensors of a release checkpoint, with the ``module.``/``model.``/
    ``_orig_mod.`` prefixes removed, plus the dropped schedule-buffer keys and the epoch."""
    if isinstance(blob, Mapping) and blob.get("format", "").startswith("proact-model"):
        raise CheckpointError(
            f"{source}: this is a proact model.pt, not one of the authors' checkpoints; "
            "load it with proact.training.checkpoint.load_model"
        )
    state = blob.get("model_state_dict", blob) if isinstance(blob, Mapping) else None
    if not isinstance(state, Mapping) or not state or not all(isinstance(v, Tensor) for v in state.values()):
        raise CheckpointError(
            f"{source}: not a ProAct-Official checkpoint: expected a dict with "
            "'model_state_dict' (name -> tensor), as their Gesture_trainer saves"
        )
    net, dropped = {}, []
    for key, value in state.items():
        k = key.replace("_orig_mod.", "")
        k = k[len("module.") :] if k.startswith("module.") else k
        if k.startswith("model."):
            net[k[len("model.") :]] = value
        elif k in SCHEDULE_BUFFERS:
            dropped.append(key)
        else:
            net[k] = value  # reported as unexpected by convert_state
    epoch = blob.get("epoch") if isinstance(blob, Mapping) else None
    return net, dropped, int(epoch) if isinstance(epoch, int) else None


def _rename(key: str, rules) -> tuple[str, bool] | None:
    for pat, rep, squeeze in rules:
        m = re.fullmatch(pat, key)
        if m:
            return m.expand(rep), squeeze
    return None


def convert_state(net: Mapping[str, Tensor], controlnet: bool, source: str) -> Converted:
    """Rename ``net`` (see :func:`network_state`) to proact's keys.

    Raises:
        CheckpointError: keys that are none of the release's (all listed), or a duplicated
            decoder whose two copies differ.
    """
    rules, unused, dups = rules_for(controlnet)
    out = Converted(state={}, origin={})
    unknown = []
    for key, value in net.items():
        dup = next((orig for pat, orig in dups.items() if re.match(pat, key)), None)
        if dup is not None:
            twin = re.sub(next(p for p in dups if re.match(p, key)), dup, key)
            if twin in net and not torch.equal(net[twin], value):
                raise CheckpointError(
                    f"{source}: {key} differs from {twin}, which the release shares with it"
                )
            out.dropped.append(key)
            continue
        if any(re.fullmatch(p, key) for p in unused):
            out.dropped.append(key)
            continue
        hit = _rename(key, rules)
        if hit is None:
            unknown.append(key)
            continue
        ours, squeeze = hit
        out.state[ours] = value.squeeze(-1) if squeeze and value.dim() == 3 else value
        out.origin[ours] = key
    if unknown:
        kind = "ControlNet" if controlnet else "audio model"
        raise CheckpointError(
            f"{source}: {len(unknown)} keys are not the released {kind}'s "
            f"(another architecture, or the wrong config?): {list_keys(unknown)}"
        )
    return out


def check_against(model: torch.nn.Module, conv: Converted, source: str) -> None:
    """Every tensor of ``model`` present with its shape, nothing left over
    (:func:`proact.core.export.check_state_dict` under the release's key names).

    Raises:
        CheckpointError: listing the missing keys, the unexpected ones (the release's names),
            and every shape mismatch as ``their_key (checkpoint shape) vs model our_key (model shape)``.
    """
    check_state_dict(
        model.state_dict(),
        conv.state,
        source,
        name_of=conv.origin,
        what="the checkpoint does not fit the released architecture of the config",
        shape_hint=" (the config disagrees with the weights)",
    )


def read_release_checkpoint(path: str | Path, controlnet: bool) -> Converted:
    """Read one of the authors' ``model_<epoch>.pt`` files (weights-only) and convert it."""
    p = Path(path)
    blob = _torch_load(p)
    net, schedule, epoch = network_state(blob, str(p))
    is_cn = any(k.startswith(("base_dit.", "control_net.")) for k in net)
    if is_cn != controlnet:
        want, got = (
            ("the ControlNet", "the audio model") if controlnet else ("the audio model", "the ControlNet")
        )
        raise CheckpointError(f"{p}: the config describes {want} but the checkpoint holds {got}'s weights")
    conv = convert_state(net, controlnet, str(p))
    conv.dropped = schedule + conv.dropped
    conv.epoch = epoch
    return conv
