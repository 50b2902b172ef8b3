# Both corpora in every step (stage=joint): {"audio": batch, "text": batch}.
_target_: proact.training.data.JointDataModule
audio:
  _target_: proact.data.datamodule.AudioMotionDataModule
  root: ${paths.data_dir}/synthdyad
  batch_size: 32
  window: 60
  prefix_max: 30
text:
  _target_: proact.data.datamodule.TextMotionDataModule
  root: ${paths.data_dir}/synthdyad_text
  stats_from: ${paths.data_dir}/synthdyad   # one normalisation for both corpora: the audio corpus'
  batch_size: 32
  window: 60
  prefix_max: 30
