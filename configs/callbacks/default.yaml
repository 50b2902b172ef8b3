last_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "step{step:07d}"
  auto_insert_metric_name: false
  save_last: true           # checkpoints/last.ckpt: what ckpt_path=last / auto-resume read
  save_top_k: 0
  every_n_train_steps: 50   # set per trainer by configs/trainer_run/ (cpu: 50, gpu/ddp: 5000)
  save_on_train_epoch_end: true
loss_history:
  _target_: proact.training.callbacks.LossHistory
  dirpath: ${paths.output_dir}
  flush_every_n_steps: null  # null: every step on the CPU, trainer.log_every_n_steps on a GPU (no per-step sync)
render_samples:
  _target_: proact.training.callbacks.RenderSamples
  dirpath: ${paths.output_dir}
  num_samples: 2
  steps: 20
  every_n_epochs: 0         # 0 = only at the end of training
progress_bar:
  _target_: lightning.pytorch.callbacks.TQDMProgressBar
  refresh_rate: 10
lr_monitor:
  _target_: lightning.pytorch.callbacks.LearningRateMonitor
  logging_interval: step
snapshot_exports:            # model.pt exports at these global steps (scaling curves); [] = none
  _target_: proact.training.callbacks.ExportSnapshots
  dirpath: ${paths.output_dir}
  steps: []
