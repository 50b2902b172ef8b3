# @package _global_
# Text ControlNet on a trained `small` backbone (frozen), synthdyad_text with noise audio.
#   python -m proact.train experiment=controlnet_small backbone_ckpt=outputs/train/backbone/<time>/model.pt
defaults:
  - override /stage: controlnet
  - override /trainer: cpu
task_name: controlnet_small
model:
  net:
    expect_preset: small
trainer:
  max_steps: 400
