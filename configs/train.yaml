# Entry config of `python -m proact.train` (see proact/train.py).
#
# Groups (pick one option each on the command line, e.g. `stage=controlnet trainer=gpu`):
#   stage/      what is trained: backbone | controlnet | joint | diffusion (each picks its
#               own data and model; a new stage adds one yaml here and one LightningModule)
#   data/       LightningDataModule built with _target_
#   model/      the LightningModule with its network under `net` (built with _target_ and
#               injected, so size presets are just other model configs)
#   trainer/    lightning.Trainer arguments: cpu | gpu (bf16-mixed) | ddp (multi-GPU/node)
#               | ddp_cpu (2 CPU processes, gloo); trainer_run/ holds the settings that go
#               with each (threads, checkpoint interval)
#   logger/     csv (default) | wandb (offline without WANDB_API_KEY) | none
#   callbacks/  checkpointing (last.ckpt), progress bar, sample renders, loss history
#   experiment/ named recipes that override any of the above
#   debug/      fast_dev: tiny model, few steps, tiny data (used by the tests)
defaults:
  - _self_
  - paths: default
  - hydra: default
  - data: synthdyad
  - model: backbone_small
  - trainer: cpu
  - logger: csv
  - callbacks: default
  - stage: backbone
  # per-trainer run settings outside lightning.Trainer (threads, checkpoint interval):
  # configs/trainer_run/<the trainer's name>.yaml, so trainer=gpu brings its own
  - trainer_run: ${trainer}
  - experiment: null
  - debug: null

# one word naming the run's output folder; experiments set their own
task_name: train

seed: 0

# Lightning checkpoint to resume from: a path, `last` (this run folder's
# checkpoints/last.ckpt), or null. With null a run folder that already holds
# checkpoints/last.ckpt resumes from it automatically (set `auto_resume: false` to refuse).
ckpt_path: null
auto_resume: true

# stage=controlnet: the backbone to freeze (its model.pt, or its run folder's last.ckpt)
backbone_ckpt: null

# stage=backbone/controlnet/...: prepare data/synthdyad* automatically when missing
prepare_missing_data: true

# export model.pt at the end of fit (weights + plain config + motion format + stats)
export: true

# run the validation loop once more on the final weights and report it in results.json
final_validation: true

# validate once before training (the start of the val-loss curve); skipped when resuming
initial_validation: true

# torch intra-op threads. 1 for the CPU trainers (configs/trainer_run/cpu.yaml): on a small
# shared CPU, extra OpenMP threads that wait for busy cores made a training step 3-5x slower
# in our measurements; null = torch's default (all cores), what the GPU trainers set
threads: 1

# seed of an automatically prepared synthetic corpus
data_seed: 0

# audio feature mode (proact.core.constants.DEFAULT_TEMPOGRAM): causal (~0.2 s of feature
# look-ahead, the streaming default) or centered (~2.1 s). Missing corpora are built with
# it, a corpus recording another mode is refused, and model.pt records it (config.features)
tempogram: ${core:DEFAULT_TEMPOGRAM}

# set by debug=fast_dev: {preset, overrides, batch_size} forced onto every DiT and data
# module in the config by proact/training/shrink.py (the tests' compose-and-shrink)
shrink: null
