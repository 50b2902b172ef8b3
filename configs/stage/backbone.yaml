# @package _global_
# Audio -> motion flow-matching backbone (paper 4.2): audio dropout + Gaussian audio batches.
defaults:
  - override /data: synthdyad
  - override /model: backbone_small
stage: backbone
# CPU recipe (trainer=cpu; trainer=gpu keeps its own): bf16 autocast (~1.4x faster steps on
# this AMX CPU, no quality loss measured) and 1200 steps of the 4 x 128 `small` DiT fit in
# 2.5-5.5 minutes on 1 thread of a loaded 2-core machine (issue 29: fit 138-327 s wall,
# 140-209 CPU-s, old and new recipe alike; experiments/table2_motion/recipe/)
cpu_max_steps: 1200
cpu_precision: bf16-mixed
