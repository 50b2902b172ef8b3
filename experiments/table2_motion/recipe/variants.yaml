# Backbone recipes of the study (experiments/table2_motion/recipe/study.py): each a list of
# `python -m proact.train` overrides on top of configs/ (stage=backbone, small preset). `old`
# spells out the recipe before issue 29, so every row stays what it says after the defaults move.
old: &old
  - ++model.net.overrides.audio_kernel=5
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
# the audio conditioning path: the audio encoder's temporal conv sees 15 / 31 frames (0.5 / 1 s)
# instead of 5, so a token is modulated by the stresses its stroke is heading for
audio_k15: [*old, ++model.net.overrides.audio_kernel=15]
audio_k31: [*old, ++model.net.overrides.audio_kernel=31]
# the kept changes together (issue 29's recipe, now the defaults of configs/stage/backbone.yaml)
new: &new
  - *old
  - model.audio_dropout=0.1
  - model.gaussian_audio_prob=0.1
  - ++model.net.overrides.audio_kernel=31
  - model.optimizer.lr=2.0e-3
  - model.ema_decay=0.995
new_no_ema: [*new, model.ema_decay=0.0]
