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
  - model.sampling.audio_guidance=1.0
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
# second round (on top of `new`, 600-step ranking runs): batch size, a higher learning rate,
# a lighter smoothness term, a 2 s audio conv, no audio dropout, a faster weight average
new_b32: [*new, data.batch_size=32]
new_lr4e-3: [*new, model.optimizer.lr=4.0e-3]
new_smooth0.3: [*new, model.flow_loss.smooth_weight=0.3]
new_k61: [*new, ++model.net.overrides.audio_kernel=61]
new_drop0: [*new, model.audio_dropout=0.0]
new_ema0.99: [*new, model.ema_decay=0.99]
new_smooth3: [*new, model.flow_loss.smooth_weight=3.0]
# the window/prefix curriculum: the streaming generator always has a 30-frame prefix (the
# rest pose before the first chunk), so train only with prefixes of 15..30 or exactly 30
new_prefix15: [*new, data.prefix_min=15]
new_prefix30: [*new, data.prefix_min=30]
# flow times toward the data end (the stroke's timing is a fine detail, decided late in the
# integration): half logit-normal around t ~ 0.73, half uniform
new_t_data: [*new, model.flow_loss.time_sampling=logit_normal, model.flow_loss.time_loc=1.0, model.flow_loss.time_uniform_mix=0.5]
# third round (ninth stop). Audio guidance is sampling, not training: its rows are `new` runs
# scored with `eval_overrides=[audio_guidance=2.0,audio_guidance_until=0.3] tag=_ag2`, the
# default recipe's sampling (configs/model/backbone_small.yaml `sampling`), which `old` (and so
# `new`) switch off above. The audio encoder's 31-frame conv as a depthwise filter + pointwise
# mix (31 W + W^2 weights instead of 31 W^2: the dense conv was a third of a training step's MACs)
new_sep: [*new, ++model.net.overrides.audio_conv=separable]
# a slower weight average for the longer runs: at 3600 steps the warm-up (1 + n) / (10 + n)
# caps it at 0.9975 (~400 steps averaged) where 0.995 averages ~200
new_ema999: [*new, model.ema_decay=0.999]
# fourth round (tenth stop), on top of new_ema999 at 3,600 steps (scored with the recipe's audio
# guidance, tag _ag2). Flow times toward the noise end, where the strokes' timing is set (half
# logit-normal around t ~ 0.27, half uniform). The round's kept change is the corpus, not a
# variant: 400 clips instead of 200 (configs/data_prep/prepare_synthetic.yaml; study.py
# train_data= scores a run trained on one corpus on another's test split)
new_ema999_t_noise: [*new, model.ema_decay=0.999, model.flow_loss.time_sampling=logit_normal, model.flow_loss.time_loc=-1.0, model.flow_loss.time_uniform_mix=0.5]
# fifth round (eleventh stop), on top of new_ema999 at 3,600 steps on the 400-clip corpus (tag
# _ag2): the streaming seams. The first k frames after a clamped prefix (a chunk's first frames)
# weigh 1 + w in the flow loss (bw<w>k<k>), or every training prefix is 20..30 frames long.
# None kept: the weight fixes the seams and raises FGD above retrieval's (recipe README)
new_ema999_bw3k4: [*new, model.ema_decay=0.999, ++model.flow_loss.boundary_weight=3.0, ++model.flow_loss.boundary_frames=4]
new_ema999_prefix20: [*new, model.ema_decay=0.999, data.prefix_min=20]
new_ema999_bw7k4: [*new, model.ema_decay=0.999, ++model.flow_loss.boundary_weight=7.0, ++model.flow_loss.boundary_frames=4]
new_ema999_bw7k2: [*new, model.ema_decay=0.999, ++model.flow_loss.boundary_weight=7.0, ++model.flow_loss.boundary_frames=2]
