# python -m proact.bench rescore: recompute every metric from logs alone.
logs: null             # required: a run folder, its logs/ folder, or one .jsonl log
out: null              # null: <logs>/rescored
plots: false
