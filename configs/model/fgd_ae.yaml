# FGD feature extractor: windowed conv autoencoder, 32-d latent (proact/eval/feature_extractor.py).
defaults:
  - _optim
  - _self_
_target_: proact.eval.stages.FGDAutoencoderModule
net:
  _target_: proact.eval.feature_extractor.build_ae
  preset: ae32
  motion_dim: ${data_info:motion_dim}   # from the corpus manifest (proact/training/resolvers.py)
  window: ${data.window}
  options: {}   # named `options`, not `overrides`: debug=fast_dev shrinks DiT overrides only
