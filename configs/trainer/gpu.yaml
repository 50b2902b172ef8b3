# One GPU, bf16 autocast (use trainer.precision=16-mixed on GPUs without bf16).
defaults:
  - default
accelerator: gpu
devices: 1
precision: bf16-mixed
max_steps: 500000
val_check_interval: 5000
limit_val_batches: 50
log_every_n_steps: 50
