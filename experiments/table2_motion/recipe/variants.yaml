# Backbone recipes of the study (experiments/table2_motion/recipe/study.py): each a list of
# `python -m proact.train` overrides on top of configs/ (stage=backbone, small preset). `old`
# spells out the recipe before issue 29, so every row stays what it says after the defaults move.
old: &old
  - model.ema_decay=0.0
  - model.optimizer.lr=1.0e-3
  - model.audio_dropout=0.2
  - model.gaussian_audio_prob=0.3
  - model.flow_loss.time_sampling=uniform
  - data.batch_size=16
ema: [*old, model.ema_decay=0.995]
ema_fast: [*old, model.ema_decay=0.98]
aug_low: [*old, model.audio_dropout=0.1, model.gaussian_audio_prob=0.1]
logit_normal: [*old, model.flow_loss.time_sampling=logit_normal]
lr_2e-3: [*old, model.optimizer.lr=2.0e-3]
batch_32: [*old, data.batch_size=32]
