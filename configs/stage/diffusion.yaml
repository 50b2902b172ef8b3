# @package _global_
# DDIM/DDPM baseline on the same DiT backbone (speed and quality comparison).
defaults:
  - override /data: synthdyad
  - override /model: diffusion_small
stage: diffusion
