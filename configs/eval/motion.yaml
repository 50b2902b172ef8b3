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
# the text corpus' split the text-control rows use: test, or val to choose a recipe (its clips
# carry the same held-out captions as the test clips, on other motion)
text_split: test
out: outputs/eval_motion
# BeatAlign variants, each a column (proact.eval.motion.beats): fact (FACT/AIST++ as
# published), bailando (audio side), emage_bc (EMAGE/BEAT BC), proact (the project's own);
# the first is the headline "BeatAlign" column
beat_variants: [proact, fact, bailando, emage_bc]
sigma: 0.1           # the proact variant's sigma (s); the published variants use their own
side: motion         # motion|audio: which side the proact variant is averaged over
# R-precision / MM-Dist: t2m (T2M/MotionLCM: texts rank motions, full batches of 32, the
# partial batch dropped; fewer than 32 pairs -> the row says "not the T2M protocol") or
# proact (motions rank texts, a partial batch kept: the former table)
r_precision: t2m
# Table 2's trivial baselines (nearest-neighbour audio retrieval from the train split, a
# random train clip) and the paired per-clip bootstrap against the backbone
baselines: true
bootstrap_resamples: 2000
bootstrap_level: 0.95
bootstrap_min_clips: 10   # fewer test clips: intervals shown, nothing marked separated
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
# classifier-free guidance on the audio for chunks without intention (proact.motion.audio_guidance):
# null = the checkpoint's own sampling defaults (config.sampling of model.pt); 1 = off
audio_guidance: null
audio_guidance_until: null
# frames over which a chunk's offset from the cached motion decays (proact.motion.seam_blend):
# null = the checkpoint's sampling default; 0 = off
seam_blend: null
# a VLM re-captioning the generated motion (both base_url and model, or neither)
recaption.base_url: null
recaption.model: null
recaption.api_key_env: OPENAI_API_KEY
recaption.n_frames: 6
recaption.concurrency: 4
bertscore_model: minilm
bertscore_layers: null
plot: true
