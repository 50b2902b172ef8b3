# @package _global_
# Text-motion retrieval model on whole 5 s captioned clips of the text-motion corpus.
defaults:
  - override /data: synthdyad_text
  - override /model: retrieval
stage: retrieval
data:
  window: 150
  prefix_max: 0
callbacks:
  render_samples: null   # not a generator: nothing to sample
