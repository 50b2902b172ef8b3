# Weights & Biases: offline (files under <run>/wandb, `wandb sync` later) when WANDB_API_KEY
# is not set, online otherwise. Needs the `wandb` extra.
defaults:
  - csv
wandb:
  _target_: proact.training.loggers.wandb_logger
  project: proact
  name: ${stage}-${now:%Y%m%d-%H%M%S}
  save_dir: ${paths.output_dir}
  offline: null      # null = decide from WANDB_API_KEY
  tags: ["${stage}"]
