# Audio -> motion flow-matching backbone, `small` DiT preset (4 blocks x 128; real time on a CPU).
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.BackboneModule
net:
  _target_: proact.training.nets.build_dit
  preset: small
  motion_dim: ${data_info:motion_dim}   # from the corpus manifest (proact/training/resolvers.py)
  audio_dim: ${core:AUDIO_DIM}    # agent || user, 181 each
  overrides: {}
audio_dropout: 0.2        # per-sample audio dropout (paper)
gaussian_audio_prob: 0.3  # fraction of mini-batches whose audio is replaced by N(0, I) (paper)
# extra flow-matching loss terms (proact.motion.flow.cfm_loss): smoothness (frame-difference)
# term on the one-shot clean estimate, and the training flow-time distribution
# smoothness: v-space weight 1 cut the jitter (mean |2nd frame difference| of generated
# motion / GT) from 15x to ~3x at 400 steps where x1-space weight 1 / 5 gave 7x / 4x
flow_loss:
  smooth_weight: 1.0
  smooth_space: v           # x1: diff of x1_hat - x1 (MDM velocity loss); v: diff of v - u
  time_sampling: uniform    # uniform | logit_normal (sigmoid(time_loc + time_scale * N(0, 1)))
  time_loc: 0.0
  time_scale: 1.0
  time_uniform_mix: 0.0     # fraction of flow times drawn from U[0, 1] instead
