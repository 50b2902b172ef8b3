# Distributed data parallel over all visible GPUs; several machines: trainer.num_nodes=N
# (launch with torchrun or SLURM srun; Lightning reads the cluster environment).
defaults:
  - gpu
strategy: ddp
devices: auto
num_nodes: 1
sync_batchnorm: false
use_distributed_sampler: true
