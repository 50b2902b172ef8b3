# The released model's size (issue 28): 6 DiT blocks x 512, 8 heads, MLP 5.25 W, 2560 time
# features: 46.7 M parameters (the authors' release 46.56 M; see proact/motion/dit.py PRESETS).
defaults:
  - backbone_small
  - _self_
net:
  preset: paper
  overrides: {audio_kernel: 7}   # the preset's own value (its size, issue 28), not backbone_small's 31-frame CPU recipe
audio_dropout: 0.2        # per-sample audio dropout (paper)
gaussian_audio_prob: 0.3  # fraction of mini-batches whose audio is replaced by N(0, I) (paper)
ema_decay: 0.0
optimizer:
  lr: 1.0e-4
warmup_steps: 1000
# no audio guidance and no seam blend: backbone_small's sampling defaults are the CPU recipe's, measured on the small preset only
sampling: {audio_guidance: 1.0, audio_guidance_until: 1.0, seam_blend: 0}
