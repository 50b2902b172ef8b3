# @package _global_
# Joint-training baseline (paper ablation): audio-motion and text-motion batches in every
# step, nothing frozen. See proact/training/modules.py::JointModule for the design.
defaults:
  - override /data: joint
  - override /model: joint_small
stage: joint
