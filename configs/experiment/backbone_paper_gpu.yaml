# @package _global_
# Paper-size backbone (the released size: 6 blocks x 512, 8 heads, ~46.7 M parameters) on one GPU in bf16, 150-frame windows, lr 1e-4
# (paper: 500K steps on Photoreal; point data.root at a prepared corpus for real data).
#   python -m proact.train experiment=backbone_paper_gpu [trainer=ddp trainer.devices=8]
defaults:
  - override /stage: backbone
  - override /model: backbone_paper
  - override /trainer: gpu
task_name: backbone_paper
data:
  batch_size: 64
  window: 150
  prefix_max: ${core:DEFAULT_OVERLAP}
  num_workers: 4
