# The paper's backbone size: 6 DiT blocks, 8 heads, width 1280 (GPU; see trainer=gpu).
defaults:
  - backbone_small
  - _self_
net:
  preset: paper
optimizer:
  lr: 1.0e-4
warmup_steps: 1000
