# @package _global_
# Run settings outside lightning.Trainer that go with trainer=cpu (picked by train.yaml's
# `trainer_run: ${trainer}`, so every trainer brings its own; override any key as usual).
# One thread and a checkpoint every 50 steps: a small model on a small shared CPU, where a
# last.ckpt is a few MB and a killed run should lose little.
threads: 1
callbacks:
  last_checkpoint:
    every_n_train_steps: 50
