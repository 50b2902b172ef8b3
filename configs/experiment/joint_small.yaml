# @package _global_
# Joint-training ablation baseline with the `small` base (paper Table 2, "joint training").
#   python -m proact.train experiment=joint_small
defaults:
  - override /stage: joint
  - override /trainer: cpu
task_name: joint_small
