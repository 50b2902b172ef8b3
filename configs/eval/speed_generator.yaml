# python -m proact.eval speed suite=generator: streaming-generator speed (proact.eval.speed_generator).
preset: small
arch: {}                  # DiTConfig overrides on top of the preset, e.g. arch={mlp_ratio: 2}
steps: ${core:DEFAULT_FLOW_STEPS}
ddim_steps: ${core:DEFAULT_DDIM_STEPS}
dtype: fp32               # fp32 | bf16 | fp16, or a list: [fp32, bf16]
device: cpu
compile: false
cuda_graphs: true
eager_reference: true
window: ${core:DEFAULT_WINDOW}
overlap: ${core:DEFAULT_OVERLAP}
motion_dim: 75
text_dim: ${core:TEXT_DIM}
text_tokens: 16
batch: 1                  # StreamingGenerator streams one dyad: batch 1 only
repeats: 7
warmup: 2
rounds: 3                 # the variants alternate over this many rounds of repeats / rounds each
switch_warmup: 1          # untimed calls of a variant at the start of each later round
torch_threads: null       # default: the harness's `threads`
seed: 0
text_encoder: null        # e.g. minilm: also time encoding one intention string
target_rtf_audio: 0.20
target_rtf_controlnet: 0.35
target_fm_vs_ddim: 3.8
target_cn_overhead_gpu: 1.35
target_ms_audio_gpu: 15.0
target_ms_controlnet_gpu: 25.0
# an extra variant, the ControlNet with classifier-free guidance on its intention (a second
# branch evaluation on every step before guidance_until); guidance=1 leaves it out
guidance: 3.0
guidance_until: 0.3
# an extra variant, the audio-only path with classifier-free guidance on the audio (the default
# backbone recipe samples this way: configs/model/backbone_small.yaml `sampling`): one batch of
# 2 on every step before audio_guidance_until; 1 leaves it out
audio_guidance: 2.0
audio_guidance_until: 0.3
# every variant streams with the default backbone recipe's seam blend (configs/model/backbone_small.yaml
# `sampling`; proact.motion.seam_blend), part of each chunk's time; 0 leaves it out
seam_blend: 6
# the like-for-like row beside the paper's RTX 4090 figures: "auto" = on CUDA
paper_row: auto
paper_preset: paper
paper_window: 150
paper_overlap: ${core:DEFAULT_OVERLAP}
paper_ms_audio: 425.0     # the paper's T_gen, audio only (RTX 4090)
paper_ms_controlnet: 648.0   # the paper's T_gen with the ControlNet
