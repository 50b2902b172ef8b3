# @package _global_
# Text ControlNet on a frozen backbone (`backbone_ckpt=` is required), trained on the
# text-motion corpus with Gaussian-noise audio only, as the paper does with SeG.
defaults:
  - override /data: synthdyad_text
  - override /model: controlnet
stage: controlnet
data:
  # the frozen backbone was trained on motion normalised with its corpus' stats: the text
  # corpus must be normalised the same way, and the export carries the same stats
  stats_from: ${backbone_ckpt}
# CPU recipe (trainer=cpu; trainer=gpu keeps its own): bf16 autocast, 800 steps (~9 min on
# 1 thread of a loaded 2-core machine with the 4 x 128 backbone)
cpu_max_steps: 800
cpu_precision: bf16-mixed
