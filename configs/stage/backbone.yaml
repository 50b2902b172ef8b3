# @package _global_
# Audio -> motion flow-matching backbone (paper 4.2): audio dropout + Gaussian audio batches.
defaults:
  - override /data: synthdyad
  - override /model: backbone_small
stage: backbone
# CPU recipe (trainer=cpu; trainer=gpu keeps its own): bf16 autocast (~1.4x faster steps on
# this AMX CPU, no quality loss measured) and 1200 steps of the 4 x 128 `small` DiT fit in
# about 8-9 minutes on 1 thread of a loaded 2-core machine
cpu_max_steps: 1200
cpu_precision: bf16-mixed
