# Joint-training ablation: the ControlNet architecture around a `small` base, nothing
# frozen, trained from scratch on audio-motion + text-motion batches.
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.JointModule
net:
  _target_: proact.training.nets.build_controlnet
  base:
    preset: small
    motion_dim: ${data_info:motion_dim}   # from the corpus manifest (proact/training/resolvers.py)
    audio_dim: ${core:AUDIO_DIM}
    overrides: {}
  text_dim: ${core:TEXT_DIM}
  backbone_ckpt: null
  # the whole model trains (no frozen split); text_aux as the ControlNet's recipe
  options: {freeze_base: false, text_aux: true}
text_encoder:
  _target_: proact.motion.text.build_text_encoder
  name: minilm
audio_dropout: 0.2
gaussian_audio_prob: 0.3
text_weight: 1.0
# extra flow-matching loss terms (proact.motion.flow.cfm_loss): smoothness (frame-difference)
# term on the one-shot clean estimate, and the training flow-time distribution
# audio batches: the backbone's recipe (configs/model/backbone_small.yaml)
flow_loss:
  smooth_weight: 1.0
  smooth_space: v           # x1: diff of x1_hat - x1 (MDM velocity loss); v: diff of v - u
  time_sampling: uniform    # uniform | logit_normal (sigmoid(time_loc + time_scale * N(0, 1)))
  time_loc: 0.0
  time_scale: 1.0
  time_uniform_mix: 0.0     # fraction of flow times drawn from U[0, 1] instead
# the text task is trained exactly as the ControlNet's (configs/model/controlnet.yaml): the
# same flow-loss options on text batches, the training-only caption -> motion head, caption
# dropout; the ablation then differs from ours only in sharing one unfrozen network
text_flow_loss:
  smooth_weight: 4.0
  smooth_space: v
  time_sampling: logit_normal
  time_loc: -2.0
  time_scale: 1.0
  time_uniform_mix: 0.75
text_aux_weight: 1.0
caption_dropout: 0.15
token_dropout: 0.0
