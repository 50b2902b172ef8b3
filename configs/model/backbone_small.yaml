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
  # issue 29's CPU-budget recipe (experiments/table2_motion/recipe/README.md: each change with
  # its measured effect): the audio encoder's temporal conv sees 31 frames (1 s) instead of
  # 5, so a token's AdaLN modulation carries the stress its stroke is heading for
  overrides: {audio_kernel: 31}
# per-sample audio dropout and the fraction of mini-batches whose audio is replaced by N(0, I):
# the paper's 0.2 / 0.3 (configs/model/backbone_paper.yaml) leave 44 % of the samples without
# speech; 0.1 / 0.1 learn the audio faster on the CPU budget (recipe README). No dropout at
# all learns it a little faster still, but a ControlNet trained on that backbone follows its
# caption far less (held-out gesture accuracy 0.29 vs 0.43): kept at 0.1 (second round)
audio_dropout: 0.1
gaussian_audio_prob: 0.1
ema_decay: 0.999          # EMA of the weights exported in model.pt (0 = off; recipe README: 0.995 until the third round)
# the exported model's sampling defaults (model.pt config.sampling: every generator loaded from
# it uses them unless told otherwise): classifier-free guidance on the audio, w = 2 for the
# solver steps below flow time 0.3 (15 of 50, run as one batch of 2 with the audio zeroed; the
# null condition comes from audio_dropout above). Recipe README, third round
# seam_blend: a chunk's offset from where the cached frames were heading decays over its first
# 6 frames (proact.motion.seam_blend; sixth round of the recipe README: seam ratio median / max
# 1.46 / 3.99 -> 0.61 / 1.49 counting the blend's frames, stress BeatAlign 0.370 -> 0.356)
sampling:
  audio_guidance: 2.0
  audio_guidance_until: 0.3
  seam_blend: 6
optimizer:
  lr: 2.0e-3              # _optim.yaml's 1e-3 doubled for the small preset (recipe README)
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
