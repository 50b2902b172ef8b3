# @package _global_
# trainer=ddp_cpu: as trainer=cpu, per process (each rank runs `threads` torch threads).
defaults:
  - cpu
