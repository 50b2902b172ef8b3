# Settings of study.py (override any as key=value on its command line).
variants: [old]          # names in variants.yaml
steps: 600               # training steps of each run (its cosine schedule's length)
train_seeds: [0]
snapshots: []            # extra model.pt exports (and evaluations) along each run
eval_seeds: 2            # sampling seeds of each `python -m proact.eval motion`
data: null               # the data dir holding synthdyad/ (required): its test split scores every run
train_data: null         # the data dir a run trains on (null: data). A run trained on another corpus
                         # reuses that run's weights when its folder has model.pt + compute.json
fgd_ae: null             # FGD autoencoder model.pt (required)
out: null                # the study folder: runs, evaluations, runs.jsonl (required)
dest: experiments/table2_motion/recipe   # where `table` writes ablation.* and scaling.*
variants_file: experiments/table2_motion/recipe/variants.yaml
eval_overrides: []      # extra `python -m proact.eval motion` arguments, e.g. [audio_guidance=1]
tag: ""                 # appended to the variant's name in runs.jsonl (its eval folders: eval<tag>_step*)
