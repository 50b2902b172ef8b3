"""Settings of ``python -m proact.eval motion``: its defaults, the systems' table names, checks."""

from __future__ import annotations

from typing import Any

from proact.core.constants import DEFAULT_DDIM_STEPS, DEFAULT_FLOW_STEPS, DEFAULT_OVERLAP, DEFAULT_WINDOW
from proact.errors import ConfigError

DEFAULTS: dict[str, Any] = {
    "ckpt": None,
    "controlnet": None,
    "joint": None,
    "diffusion": None,
    "fgd_ae": None,
    "retrieval": None,
    "data": None,
    "text_data": None,
    "seeds": 3,
    "steps": DEFAULT_FLOW_STEPS,
    "ddim_steps": DEFAULT_DDIM_STEPS,
    "window": DEFAULT_WINDOW,
    "overlap": DEFAULT_OVERLAP,
    "max_clips": 0,
    "max_text_clips": 0,
    "out": "outputs/eval_motion",
    "sigma": 0.1,
    "side": "motion",
    "fgd_hop": 30,
    "threads": 1,
    "progress": True,
    "n_samples": 3,
    "text_backbone": True,
    # classifier-free guidance of the ControlNet on its intention (needs a ControlNet trained
    # with caption dropout) and the flow time from which steps run unguided: a value != 1 adds
    # the text-control row "Ours (ControlNet, guided)" beside the unguided one
    "guidance": 1.0,
    "guidance_until": 1.0,
    "recaption.base_url": None,
    "recaption.model": None,
    "recaption.api_key_env": "OPENAI_API_KEY",
    "recaption.n_frames": 6,
    "recaption.concurrency": 4,
    "bertscore_model": "minilm",
    "bertscore_layers": None,
    "plot": True,
}

NOT_MEASURED_VLM = "not measured: no VLM configured"

# table order and the paper's names
SYSTEM_LABELS = {
    "gt": "GT",
    "backbone": "Ours (backbone, audio only)",
    "controlnet": "Ours (ControlNet)",
    "controlnet_guided": "Ours (ControlNet, guided)",
    "joint": "Ours (Joint-Training)",
    "diffusion": "DDIM baseline",
    "mean_pose": "Mean pose",
    "gt_wrong_audio": "GT, wrong audio",
    "backbone_wrong_audio": "Backbone, wrong audio",
}
AUDIO_METRICS = ("fgd", "beat_align", "beat_align_audio_side", "beat_align_stress", "speed_corr", "div_k",
                 "div_kinetic")
TEXT_METRICS = ("top1", "top2", "top3", "mm_dist", "gesture_acc", "bertscore")


def check_cfg(cfg: dict) -> None:
    for k in ("seeds", "steps", "ddim_steps", "window", "overlap", "fgd_hop"):
        if not isinstance(cfg[k], int) or cfg[k] < (0 if k == "overlap" else 1):
            raise ConfigError(f"{k} must be a positive integer, got {cfg[k]!r}")
    if not isinstance(cfg["max_clips"], int) or cfg["max_clips"] < 0:
        raise ConfigError(f"max_clips must be an integer >= 0 (0 = all), got {cfg['max_clips']!r}")
    if cfg["side"] not in ("motion", "audio"):
        raise ConfigError(f"side must be 'motion' or 'audio', got {cfg['side']!r}")
    if cfg["ckpt"] is None:
        raise ConfigError("ckpt= is required: the backbone model.pt to evaluate")
    if (cfg["recaption.base_url"] is None) != (cfg["recaption.model"] is None):
        raise ConfigError("re-captioning needs both recaption.base_url= and recaption.model=")
