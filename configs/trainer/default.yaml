_target_: lightning.pytorch.Trainer
default_root_dir: ${paths.output_dir}
max_steps: 400
max_epochs: -1
check_val_every_n_epoch: null
val_check_interval: 100     # optimiser steps between validations (with check_val_every_n_epoch: null)
limit_val_batches: 4
num_sanity_val_steps: 0
log_every_n_steps: 10
gradient_clip_val: 1.0
precision: 32-true          # bf16-mixed / 16-mixed: trainer.precision=... (trainer=gpu uses bf16-mixed)
enable_progress_bar: true
deterministic: false
accumulate_grad_batches: 1
