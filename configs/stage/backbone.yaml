# @package _global_
# Audio -> motion flow-matching backbone (paper 4.2): audio dropout + Gaussian audio batches.
defaults:
  - override /data: synthdyad
  - override /model: backbone_small
stage: backbone
