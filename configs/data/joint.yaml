# Both corpora in every step (stage=joint): {"audio": batch, "text": batch}.
_target_: proact.training.data.JointDataModule
audio:
  _target_: proact.data.datamodule.AudioMotionDataModule
  root: ${paths.data_dir}/synthdyad
  batch_size: 32
  window: ${core:DEFAULT_WINDOW}
  prefix_max: ${core:DEFAULT_OVERLAP}
  stats_from: [ "${paths.data_dir}/synthdyad", "${paths.data_dir}/synthdyad_text" ]
text:
  _target_: proact.data.datamodule.TextMotionDataModule
  root: ${paths.data_dir}/synthdyad_text
  stats_from: [ "${paths.data_dir}/synthdyad", "${paths.data_dir}/synthdyad_text" ]   # one normalisation for both
  batch_size: 32
  window: ${core:DEFAULT_WINDOW}
  prefix_max: ${core:DEFAULT_OVERLAP}
  crop: span    # windows around the annotated gesture (see data/synthdyad_text.yaml)
