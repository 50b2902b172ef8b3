# @package _global_
# FGD feature extractor for a motion format: an autoencoder on 60-frame windows of the
# audio-motion corpus (`data=` picks the corpus; its motion format fixes the extractor).
defaults:
  - override /data: synthdyad
  - override /model: fgd_ae
stage: fgd_ae
data:
  prefix_max: 0
callbacks:
  render_samples: null   # not a generator: nothing to sample
