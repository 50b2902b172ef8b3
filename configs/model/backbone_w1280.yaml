# 6 DiT blocks x width 1280, 8 heads (255 M parameters): the paper's "hidden width 1280" read as
# the model width; the `paper` preset before issue 28 (now the released model's size, 46.7 M).
defaults:
  - backbone_small
  - _self_
net:
  preset: w1280
optimizer:
  lr: 1.0e-4
warmup_steps: 1000
# no audio guidance and no seam blend: backbone_small's sampling defaults are the CPU recipe's, measured on the small preset only
sampling: {audio_guidance: 1.0, audio_guidance_until: 1.0, seam_blend: 0}
