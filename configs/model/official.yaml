# The authors' released architecture (ProActRobot/ProAct-Official 6b3affcc,
# configs/inference/controlnet.yaml `model:`) as a proact backbone: 6 Conformer blocks x 512,
# 8 heads, time embedding 1280, causal attention (46.55 M parameters with 31 motion values),
# trained by proact's flow-matching recipe (proact.motion.official.OfficialFlowNet). Their own
# weights come in through data_prep/import_official_model.py instead.
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.BackboneModule
net:
  _target_: proact.motion.official.build_official_net
  flow: true
  state: 1                  # the release's dialogue state (0, 1, 2) given to every frame
  config:
    width: 512
    motion_dim: ${data_info:motion_dim}
    time_dim: 1280
    max_len: 150             # the release's window (window_size_max_len), not the streaming window
    depth: 6
    stream_dim: ${core:FEATURES_PER_STREAM}  # one speaker; the network reads agent || user (AUDIO_DIM)
    heads: 8
    mlp_ratio: 4.0
    conv_kernel: 3
    encoder_kernel: 3
    causal_diagonal: 1
    mask: causalMask
# the training options as backbone_small sets them (proact's recipe, not the release's)
audio_dropout: 0.2
gaussian_audio_prob: 0.3
flow_loss:
  smooth_weight: 1.0
  smooth_space: v
  time_sampling: uniform
  time_loc: 0.0
  time_scale: 1.0
  time_uniform_mix: 0.0
optimizer:
  lr: 1.0e-4
