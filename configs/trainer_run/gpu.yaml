# @package _global_
# trainer=gpu: torch's default thread count (the data pipeline may use the host's cores),
# and last.ckpt every 5000 steps, with the validation (trainer.val_check_interval): a
# paper-preset checkpoint with its AdamW state is ~3 GB, so every 50 steps would spend the
# run writing checkpoints. To checkpoint by time instead:
#   callbacks.last_checkpoint.every_n_train_steps=null
#   +callbacks.last_checkpoint.train_time_interval._target_=datetime.timedelta
#   +callbacks.last_checkpoint.train_time_interval.minutes=30
threads: null
callbacks:
  last_checkpoint:
    every_n_train_steps: 5000
