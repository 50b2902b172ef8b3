"""Architecture of the authors' released gesture model (ProActRobot/ProAct-Official, commit
6b3affcc), as a plain dataclass read from their ``model:`` / ``controlnet:`` YAML sections.

Their names -> ours: ``latent_dim`` width, ``time_emb_dim`` time_dim, ``window_size_max_len``
max_len, ``block_depth`` depth, ``mfcc_dim`` stream_dim (one speaker), ``num_att_heads`` heads,
``conv_kernel_size`` conv_kernel, ``encoder_kernel_size`` encoder_kernel,
``causal_mask_diagonal`` causal_diagonal, ``mask_sel`` mask; the ControlNet section's
``clip_dim``, ``text_latent_dim``, ``text_encoder_layers``, ``text_length``, ``max_time_len``.
Training-only settings (dropouts, DropKey) do not change inference and are not kept. Settings
the release's code defines but its configuration does not use (cross-attention conditioning,
the banded mask) are refused rather than silently mis-built.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

from proact.errors import ConfigError

# the release's TextTemporalEncoder hard-codes these (model_for_interaction_7_cfg_mfcc.py)
RELEASE_TEXT_HEADS = 16
RELEASE_TEXT_FF_MULT = 2.0

_RENAMES = {
    "latent_dim": "width",
    "motion_dim": "motion_dim",
    "time_emb_dim": "time_dim",
    "window_size_max_len": "max_len",
    "block_depth": "depth",
    "mfcc_dim": "stream_dim",
    "num_att_heads": "heads",
    "mlp_ratio": "mlp_ratio",
    "conv_kernel_size": "conv_kernel",
    "encoder_kernel_size": "encoder_kernel",
    "causal_mask_diagonal": "causal_diagonal",
    "mask_sel": "mask",
}
_TEXT_RENAMES = {
    "clip_dim": "text_dim",
    "text_latent_dim": "text_width",
    "text_encoder_layers": "text_layers",
    "text_length": "text_length",
    "max_time_len": "text_time_len",
}
_IGNORED = {
    "style_encode",
    "cond_dropout_rate",
    "attention_dropout_p",
    "conv_dropout_p",
    "use_DropKey",
    "mask_ratio",
    "frame_rate",
    "upper_offset",
    "lower_offset",
    "base_dit_checkpoint",
}


@dataclass
class OfficialConfig:
    """Hyper-parameters of :class:`~proact.motion.official.model.OfficialGestureNet` (and,
    with ``controlnet=True``, of its text ControlNet). Defaults: none that matter; build it
    from the release's YAML with :meth:`from_release`."""

    width: int
    motion_dim: int
    time_dim: int
    max_len: int
    depth: int
    stream_dim: int
    heads: int
    mlp_ratio: float = 4.0
    conv_kernel: int = 3
    encoder_kernel: int = 3
    causal_diagonal: int = 1
    mask: str = "causalMask"
    time_steps: int = 5000  # rows of the release's time-embedding table
    n_timestep: int = 1000  # the sampler's time grid: index = round(t * (n_timestep - 1))
    controlnet: bool = False
    text_dim: int = 512
    text_width: int = 512
    text_layers: int = 2
    text_length: int = 77
    text_time_len: int = 150
    text_heads: int = RELEASE_TEXT_HEADS
    text_ff_mult: float = RELEASE_TEXT_FF_MULT

    def __post_init__(self) -> None:
        if self.width % self.heads:
            raise ConfigError(f"OfficialConfig: width {self.width} is not divisible by heads {self.heads}")
        if self.mask not in ("causalMask", "no_mask"):
            raise ConfigError(f"OfficialConfig: mask must be 'causalMask' or 'no_mask', got {self.mask!r}")
        if self.conv_kernel % 2 == 0:
            raise ConfigError(f"OfficialConfig: conv_kernel must be odd, got {self.conv_kernel}")
        if self.encoder_kernel != 3:  # the release pads its motion encoder by 1 frame each side
            raise ConfigError(
                f"OfficialConfig: encoder_kernel must be 3 (the release pads 1 frame), got {self.encoder_kernel}"
            )
        if self.controlnet and self.text_width != self.width:
            raise ConfigError(
                f"OfficialConfig: text_width {self.text_width} must equal width {self.width} "
                "(the text context is added to the conditioning)"
            )
        for name in ("width", "motion_dim", "time_dim", "max_len", "depth", "stream_dim", "heads"):
            if int(getattr(self, name)) <= 0:
                raise ConfigError(f"OfficialConfig: {name} must be positive, got {getattr(self, name)}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OfficialConfig:
        unknown = set(d) - {f.name for f in fields(cls)}
        if unknown:
            raise ConfigError(f"OfficialConfig: unknown fields {sorted(unknown)}")
        return cls(**dict(d))

    @classmethod
    def from_release(
        cls, model: Mapping[str, Any], controlnet: Mapping[str, Any] | None = None, source: str = "config"
    ) -> OfficialConfig:
        """From the release's ``model:`` section (and ``controlnet:`` for the text model)."""
        strategy = model.get("condition_strategy", "adaptive_layer_norm")
        if strategy != "adaptive_layer_norm":
            raise ConfigError(
                f"{source}: model.condition_strategy {strategy!r} is not the released "
                "'adaptive_layer_norm' (the release's code raises NotImplementedError for it too)"
            )
        kw = _translate(model, _RENAMES, "model", source)
        if controlnet is not None:
            kw.update(_translate(controlnet, _TEXT_RENAMES, "controlnet", source))
            kw["controlnet"] = True
        return cls(**kw)


def _translate(
    section: Mapping[str, Any], names: Mapping[str, str], where: str, source: str
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in section.items():
        if key in names:
            out[names[key]] = value
        elif key not in _IGNORED and key != "condition_strategy":
            raise ConfigError(f"{source}: unknown key {where}.{key} for the released architecture")
    missing = [
        k
        for k, ours in names.items()
        if ours not in out
        and where == "model"
        and k
        in (
            "latent_dim",
            "motion_dim",
            "time_emb_dim",
            "window_size_max_len",
            "block_depth",
            "mfcc_dim",
            "num_att_heads",
        )
    ]
    if missing:
        raise ConfigError(f"{source}: {where} section lacks {missing}")
    return out
