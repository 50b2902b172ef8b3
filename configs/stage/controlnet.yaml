# @package _global_
# Text ControlNet on a frozen backbone (`backbone_ckpt=` is required), trained on the
# text-motion corpus with Gaussian-noise audio only, as the paper does with SeG.
defaults:
  - override /data: synthdyad_text
  - override /model: controlnet
stage: controlnet
