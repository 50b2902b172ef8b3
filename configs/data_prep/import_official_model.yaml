# python data_prep/import_official_model.py: one of the authors' checkpoints (ProAct-Official,
# Gesture_trainer's model_<epoch>.pt) -> a proact model.pt with its hash.
ckpt: null                # required: their checkpoint file
config: null              # required: their YAML (configs/inference/controlnet.yaml for the ControlNet)
out: null                 # required: the model.pt to write
kind: auto                # auto (from the checkpoint's keys) | audio | controlnet
# the feature layout recorded in the export: the release's 181-d features (their server's
# StreamingAudioFeatureExtractor: MFCC 20 + delta 20 + chroma_cqt 12 + onset 1 + tempogram 128
# at 15360 Hz, hop 512 = 30 fps; librosa's centred tempogram)
features:
  layout: official
  tempogram: centered
  fps: 30
  dim: 181
