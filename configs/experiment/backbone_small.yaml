# @package _global_
# The default run spelled out: `small` audio->motion backbone on synthdyad, CPU, ~600 steps.
#   python -m proact.train experiment=backbone_small
defaults:
  - override /stage: backbone
  - override /model: backbone_small
  - override /trainer: cpu
task_name: backbone_small
