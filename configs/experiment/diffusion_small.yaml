# @package _global_
# DDPM-trained `small` DiT, sampled with DDIM-200 by `proact.eval speed suite=generator`.
#   python -m proact.train experiment=diffusion_small
defaults:
  - override /stage: diffusion
  - override /trainer: cpu
task_name: diffusion_small
