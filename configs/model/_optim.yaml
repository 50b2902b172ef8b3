# shared optimiser/schedule defaults (included by the model configs)
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 1.0e-3        # the paper uses 1e-4 for 500K steps; a CPU run of a few hundred steps needs more
  weight_decay: 0.0
  betas: [0.9, 0.99]
warmup_steps: 50
decay: cosine
total_steps: ${trainer.max_steps}   # schedule length; <= 0 = no decay
min_lr_ratio: 0.1
