# Text ControlNet on a frozen backbone. The base architecture is read from backbone_ckpt
# (the `backbone_net` resolver, proact/training/resolvers.py), so this config works for
# every backbone preset.
defaults:
  - _optim
  - _self_
_target_: proact.training.modules.ControlNetModule
net:
  _target_: proact.training.nets.build_controlnet
  base: ${backbone_net:${.backbone_ckpt}}   # the backbone checkpoint's build_dit arguments
  text_dim: ${core:TEXT_DIM}              # all-MiniLM-L6-v2 features
  backbone_ckpt: ${backbone_ckpt}
  expect_preset: null        # set e.g. `small` to insist on a backbone preset
  # text_aux: a training-only head predicting the clean window from the caption, so the text
  # adapter learns from the first step (behind the zero projection and zero links it gets no
  # gradient at initialisation). Measured on synthdyad_text (640 clips, 800 steps, 4 x 128
  # backbone): without it the branch ignored the caption (flow loss with the right vs a
  # shuffled caption 1.47 vs 1.46 at t = 0.02) and every caption gave the same gesture; with
  # it 0.66 vs 1.97 on train captions and sampled gestures followed the caption
  options:
    text_aux: true
    text_labels: ${data_info:labels}   # the text corpus' gestures: the text_cls head's classes
  expect_motion_format: ${data_info:motion_format}   # the backbone must have the data's format
text_encoder:
  _target_: proact.motion.text.build_text_encoder
  name: minilm
# the backbone's sampling defaults (its audio guidance and seam blend), for the chunks run without intention
sampling: ${backbone_sampling:${backbone_ckpt}}
noise_audio: true            # the text corpus has no speech: N(0, I) audio for every sample (paper)
# extra flow-matching loss terms (proact.motion.flow.cfm_loss): smoothness (frame-difference)
# term on the one-shot clean estimate, and the training flow-time distribution
# time sampling: the caption only matters near the noise end (a 60-frame x_t already shows
# the gesture from t ~ 0.1 on), so a quarter of the flow times are drawn around t ~ 0.12
# (logit-normal -2, 1), the rest uniform (the late steps must still denoise). Without
# text_aux, at 400 steps: loss gap correct vs shuffled captions at t = 0.1 0.049 with half
# logit-normal vs 0.018 all uniform
# smoothness: the branch's velocity error had most of its energy frame to frame (generated
# text-corpus motion jittered at 35-50x the ground truth's second difference without it,
# ~20x with weight 4 in v space and half the flow times uniform, 14-17x with 3/4 uniform)
flow_loss:
  smooth_weight: 4.0
  smooth_space: v           # x1: diff of x1_hat - x1 (MDM velocity loss); v: diff of v - u
  time_sampling: logit_normal  # uniform | logit_normal (sigmoid(time_loc + time_scale * N(0, 1)))
  time_loc: -2.0
  time_scale: 1.0
  # fraction of flow times drawn from U[0, 1] instead: 0.75 vs 0.5 (with text_aux and the
  # smoothness term, 800 steps, 640 clips): jitter 14x vs 20x GT, held-out gesture accuracy
  # 0.43 vs 0.44 (64 clips, GestureClassifier)
  time_uniform_mix: 0.75
text_lr_scale: 1.0           # learning-rate multiplier of the text adapter (its signal lives at low flow times)
text_aux_weight: 1.0         # weight of the text_aux head's MSE (0 = off; needs net.options.text_aux)
# weight of the text_cls head's cross-entropy (0 = off; needs net.options.text_labels): the
# adapter learns to name the caption's gesture, which is what held-out wording must map to
text_cls_weight: 1.0
caption_dropout: 0.15        # empty caption in this fraction of samples: enables guidance= at inference
# model guidance (proact.motion.model_guidance): the conditional samples below flow time
# model_guidance_until (the module's default: 1, every flow time; a key here overrides it)
# learn the caption-guided field at scale model_guidance (1 = off), so the plain, one-pass
# sampling follows the caption as guidance= would. One extra forward without gradient per step
# (training CPU-s 281 -> 322-425 on shared cores). Measured on the twelfth stop's demo backbone
# (800 steps, 64 val clips x 3 held-out captions, 3 sampling seeds; recipe README, seventh
# round): off 0.526; w = 2 / 3 / 5 / 8 until 0.3: 0.573 / 0.568 / 0.589 / 0.599; w = 3 / 5 at
# every flow time: 0.630 (two training seeds: 0.630 / 0.630) / 0.635
model_guidance: 3.0
# word dropout: hide each caption token (after the first) with this probability while
# training. Off: at 0.2 (640 clips, GestureClassifier on 64 test clips x 3 held-out captions)
# held-out accuracy 0.41 at 800 steps and 0.41 at 1500 steps vs 0.44 without it
token_dropout: 0.0
