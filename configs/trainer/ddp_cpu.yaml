# Two CPU processes, DDP over gloo (what the DDP tests run; also a way to use 2+ sockets):
# python -m proact.train trainer=ddp_cpu [trainer.devices=N]. Each process runs
# `threads` torch threads and loads a per-rank batch of data.batch_size, so the global
# batch is devices x data.batch_size.
defaults:
  - cpu
strategy: ddp
devices: 2
num_nodes: 1
use_distributed_sampler: true
