# @package _global_
# trainer=ddp: as trainer=gpu (rank 0 alone writes the checkpoint).
defaults:
  - gpu
