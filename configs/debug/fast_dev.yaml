# @package _global_
# Tiny model, a few steps, tiny data: every experiment runs with this in the tests.
# The tests also point paths.data_dir at a small corpus they prepare themselves.
defaults:
  - override /logger: csv
task_name: debug
trainer:
  max_steps: 4
  val_check_interval: 2
  limit_val_batches: 1
  log_every_n_steps: 1
  enable_progress_bar: false
  gradient_clip_val: 1.0
callbacks:
  last_checkpoint:
    every_n_train_steps: 2
  render_samples:
    num_samples: 1
    steps: 2
    max_frames: 4
  progress_bar: null
logger:
  csv:
    flush_logs_every_n_steps: 1
model:
  warmup_steps: 0
shrink:                  # applied by proact/training/shrink.py to every DiT preset and batch size
  preset: tiny
  overrides: {width: 32, depth: 1, heads: 2, mlp_ratio: 2.0}
  batch_size: 4
  num_workers: 0
initial_validation: false
