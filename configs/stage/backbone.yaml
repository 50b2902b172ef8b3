# @package _global_
# Audio -> motion flow-matching backbone (paper 4.2): audio dropout + Gaussian audio batches.
defaults:
  - override /data: synthdyad
  - override /model: backbone_small
stage: backbone
# CPU recipe (trainer=cpu; trainer=gpu keeps its own): bf16 autocast (~1.4x faster steps on
# this AMX CPU, no quality loss measured) and 3600 steps of the 4 x 128 `small` DiT: ~580
# CPU-s (0.16 s a step on 1 thread of the project's 2-core machine). The demo trains the two
# evaluation models on the other core meanwhile, so the 2,400 steps over the former 1200 cost
# it ~6 minutes; they lift speed corr. 0.555 -> 0.59 (+ audio guidance 0.62) on its test split
# (issue 29, experiments/table2_motion/recipe/)
cpu_max_steps: 3600
cpu_precision: bf16-mixed
