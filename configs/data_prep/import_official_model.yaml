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
