# python data_prep/import_official_model.py: one of the authors' checkpoints (ProAct-Official,
# Gesture_trainer's model_<epoch>.pt) -> a proact model.pt with its hash.
ckpt: null                # required: their checkpoint file
config: null              # required: their YAML (configs/inference/controlnet.yaml for the ControlNet)
out: null                 # required: the model.pt to write
kind: auto                # auto (from the checkpoint's keys) | audio | controlnet
# optional normalisation stats.npz: motion_mean/std (31) and audio_mean/std (181, both speakers).
# The release's scalers are joblib pickles (proact never unpickles); with joblib and sklearn:
#   python -c "import joblib, numpy as np; o = joblib.load('output_scaler.sav'); i = joblib.load('input_scaler.sav');
#              np.savez('stats.npz', motion_mean=o.mean_, motion_std=o.scale_, audio_mean=i.mean_, audio_std=i.scale_)"
stats: null
# the feature layout recorded in the export: the release's 181-d features (their server's
# StreamingAudioFeatureExtractor: MFCC 20 + delta 20 + chroma_cqt 12 + onset 1 + tempogram 128
# at 15360 Hz, hop 512 = 30 fps; librosa's centred tempogram)
features:
  layout: official
  tempogram: centered
  fps: 30
  dim: 181
# the dialogue state (stand 0 | sit 1 | walk 2, their state/<name>.txt words) every frame is
# generated under when proact streams the imported audio model (runtime, eval, bench): the G1
# stands while it gestures. Recorded in the export (config.official.stream_state).
stream_state: 0
# the caption encoder an imported ControlNet's text branch reads (recorded in its export as
# config.text_encoder; the audio model has none): the release's server feeds CLIP ViT-B/32's
# last hidden states of the intent caption padded to 77 tokens, all 77 visible (512-d; their
# MOTION_CLIP_MODEL). Offline, point path at a local copy (config.json + tokenizer). The
# checkpoint has no projection from other sizes: proact's 384-d MiniLM cannot feed it.
text_encoder:
  name: clip              # clip | minilm (proact.motion.official.text)
  path: openai/clip-vit-base-patch32
  max_length: 77
  padding: max_length     # max_length: the release's rule; longest: proact's zero padding + mask
  dim: 512                # the feature size it gives, checked against the checkpoint's clip_dim
