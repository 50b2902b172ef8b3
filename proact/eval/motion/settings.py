"""Settings of ``python -m proact.eval motion``: its defaults, the systems' table names, checks."""

from __future__ import annotations

from typing import Any

from proact.cli import load_defaults
from proact.errors import ConfigError
from proact.eval.motion.beats import VARIANTS as BEAT_VARIANTS

DEFAULTS: dict[str, Any] = load_defaults("eval/motion")
"""The command's defaults, from ``configs/eval/motion.yaml``."""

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
    "nn_retrieval": "NN audio retrieval (train clip)",
    "random_train": "Random train clip",
    "gt_wrong_audio": "GT, wrong audio",
    "backbone_wrong_audio": "Backbone, wrong audio",
}
AUDIO_METRICS = (
    "fgd",
    "beat_align",
    "beat_align_audio_side",
    "beat_align_stress",
    "speed_corr",
    "div_k",
    "div_kinetic",
    "div_kinetic_bailando",
    "clips_without_motion_beats",
    "clips_without_audio_beats",
    *(f"beat_align_{v}" for v in BEAT_VARIANTS),
    *(f"clips_without_motion_beats_{v}" for v in BEAT_VARIANTS),
)
# per-clip metrics the paired bootstrap compares against the backbone
PAIRED_METRICS = (*(f"beat_align_{v}" for v in BEAT_VARIANTS), "beat_align_stress", "speed_corr")
TEXT_METRICS = ("top1", "top2", "top3", "mm_dist", "gesture_acc", "speed_ratio", "accel_ratio", "bertscore")


def check_cfg(cfg: dict) -> None:
    for k in ("seeds", "steps", "ddim_steps", "window", "overlap", "fgd_hop"):
        if not isinstance(cfg[k], int) or cfg[k] < (0 if k == "overlap" else 1):
            raise ConfigError(f"{k} must be a positive integer, got {cfg[k]!r}")
    if not isinstance(cfg["max_clips"], int) or cfg["max_clips"] < 0:
        raise ConfigError(f"max_clips must be an integer >= 0 (0 = all), got {cfg['max_clips']!r}")
    if cfg["text_split"] not in ("test", "val"):
        raise ConfigError(f"text_split must be 'test' or 'val', got {cfg['text_split']!r}")
    if cfg["side"] not in ("motion", "audio"):
        raise ConfigError(f"side must be 'motion' or 'audio', got {cfg['side']!r}")
    bv = cfg["beat_variants"]
    if not isinstance(bv, list) or not bv or any(v not in BEAT_VARIANTS for v in bv):
        raise ConfigError(f"beat_variants must be a non-empty list of {BEAT_VARIANTS}, got {bv!r}")
    if cfg["r_precision"] not in ("t2m", "proact"):
        raise ConfigError(f"r_precision must be 't2m' or 'proact', got {cfg['r_precision']!r}")
    if not isinstance(cfg["bootstrap_resamples"], int) or cfg["bootstrap_resamples"] < 100:
        raise ConfigError(
            f"bootstrap_resamples must be an integer >= 100, got {cfg['bootstrap_resamples']!r}"
        )
    if not isinstance(cfg["bootstrap_min_clips"], int) or cfg["bootstrap_min_clips"] < 2:
        raise ConfigError(f"bootstrap_min_clips must be an integer >= 2, got {cfg['bootstrap_min_clips']!r}")
    if cfg["ckpt"] is None:
        raise ConfigError("ckpt= is required: the backbone model.pt to evaluate")
    if (cfg["recaption.base_url"] is None) != (cfg["recaption.model"] is None):
        raise ConfigError("re-captioning needs both recaption.base_url= and recaption.model=")
