# Contrastive text-motion retrieval model (TMR-style) for R-precision and gesture accuracy.
defaults:
  - _optim
  - _self_
_target_: proact.eval.stages.RetrievalModule
net:
  _target_: proact.eval.retrieval.build_retrieval
  preset: tmr_small
  motion_dim: ${data_info:motion_dim}   # from the corpus manifest (proact/training/resolvers.py)
  text_dim: ${core:TEXT_DIM}     # all-MiniLM-L6-v2 features
  options: {}   # named `options`, not `overrides`: debug=fast_dev shrinks DiT overrides only
text_encoder:
  _target_: proact.motion.text.build_text_encoder
  name: minilm
