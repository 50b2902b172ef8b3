# Text ControlNet on a frozen backbone. The base architecture is read from backbone_ckpt
# (proact.train fills `net.base`), so this config works for every backbone preset.
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.ControlNetModule
net:
  _target_: proact.training.nets.build_controlnet
  base: null                 # = the backbone checkpoint's build_dit arguments
  text_dim: 384              # all-MiniLM-L6-v2 features
  backbone_ckpt: ${backbone_ckpt}
  expect_preset: null        # set e.g. `small` to insist on a backbone preset
  options: {}
text_encoder:
  _target_: proact.motion.text.build_text_encoder
  name: minilm
noise_audio: true            # the text corpus has no speech: N(0, I) audio for every sample (paper)
# extra flow-matching loss terms (proact.motion.flow.cfm_loss): smoothness (frame-difference)
# term on the one-shot clean estimate, and the training flow-time distribution
# time sampling: the caption only matters near the noise end (a 60-frame x_t already shows
# the gesture from t ~ 0.1 on), so half the flow times are drawn around t ~ 0.12
# (logit-normal -2, 1) and half uniform. Measured at 400 steps on the same backbone: loss gap
# correct vs shuffled captions at t = 0.1 0.049 (this) vs 0.018 (uniform)
flow_loss:
  smooth_weight: 0.0
  smooth_space: x1          # x1: diff of x1_hat - x1 (MDM velocity loss); v: diff of v - u
  time_sampling: logit_normal  # uniform | logit_normal (sigmoid(time_loc + time_scale * N(0, 1)))
  time_loc: -2.0
  time_scale: 1.0
  time_uniform_mix: 0.5     # fraction of flow times drawn from U[0, 1] instead
text_lr_scale: 1.0           # learning-rate multiplier of the text adapter (its signal lives at low flow times)
