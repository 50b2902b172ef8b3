# The released model's size (issue 28): 6 DiT blocks x 512, 8 heads, MLP 5.25 W, 2560 time
# features: 46.7 M parameters (the authors' release 46.56 M; see proact/motion/dit.py PRESETS).
defaults:
  - backbone_small
  - _self_
net:
  preset: paper
optimizer:
  lr: 1.0e-4
warmup_steps: 1000
