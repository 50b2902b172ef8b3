# python -m proact.eval motion: Table 2 and the text-control table (proact.eval.motion).
ckpt: null           # required: the backbone model.pt
controlnet: null
joint: null
diffusion: null
fgd_ae: null
retrieval: null
data: null
text_data: null
seeds: 3
steps: ${core:DEFAULT_FLOW_STEPS}
ddim_steps: ${core:DEFAULT_DDIM_STEPS}
window: ${core:DEFAULT_WINDOW}
overlap: ${core:DEFAULT_OVERLAP}
max_clips: 0         # 0: every test clip
max_text_clips: 0
out: outputs/eval_motion
sigma: 0.1
side: motion         # motion|audio: which side the beat-alignment figure is taken on
fgd_hop: 30
threads: 1
progress: true
n_samples: 3
text_backbone: true
# classifier-free guidance of the ControlNet on its intention (needs a ControlNet trained
# with caption dropout) and the flow time from which steps run unguided: a value != 1 adds
# the text-control row "Ours (ControlNet, guided)" beside the unguided one
guidance: 1.0
guidance_until: 1.0
# a VLM re-captioning the generated motion (both base_url and model, or neither)
recaption.base_url: null
recaption.model: null
recaption.api_key_env: OPENAI_API_KEY
recaption.n_frames: 6
recaption.concurrency: 4
bertscore_model: minilm
bertscore_layers: null
plot: true
