# The text ControlNet at the released model's size (issue 28): on a `paper` backbone it has
# 100.4 M parameters with the base (the authors' release: 99.81 M). The copy's AdaLN
# text-modulation path (text_modulation, 9.4 M at width 512) is off: with it the network is
# 109.8 M, 10 % over the release, whose branch conditions the copy through its additive
# text context only (ControlNet_DiT in src/motion/model/model_for_interaction_7_cfg_mfcc.py).
defaults:
  - controlnet
  - _self_
net:
  expect_preset: paper
  options:
    text_aux: true
    text_modulation: false
