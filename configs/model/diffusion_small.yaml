# DDPM-trained DiT (`small`) sampled with DDIM: the diffusion baseline on the same backbone.
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.DiffusionModule
net:
  _target_: proact.training.nets.build_dit
  preset: small
  motion_dim: ${data_info:motion_dim}   # from the corpus manifest (proact/training/resolvers.py)
  audio_dim: ${core:AUDIO_DIM}
  overrides: {}
num_timesteps: 1000
schedule: cosine
prediction: epsilon
audio_dropout: 0.2
gaussian_audio_prob: 0.3
