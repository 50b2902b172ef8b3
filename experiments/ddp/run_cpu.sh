#!/bin/bash
# DDP, 2 CPU processes (gloo) vs 1 process, same global batch (4) and seed, 50 steps of the
# fast-dev backbone on a tiny fixture corpus; prints the fixed-eval val loss of both and
# their relative difference per seed (the issue 16 target: within 2 %).
# usage: experiments/ddp/run_cpu.sh [seed ...]   (default: 0 1 2; ~2 min a seed on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
P=${PYTHON:-.venv/bin/python}
W=${WORK:-/tmp/proact_ddp_cpu}
seeds=${*:-0 1 2}
export PROACT_G1_MJCF=${PROACT_G1_MJCF:-$PWD/../shared/assets/unitree_g1/g1_23dof.xml} HF_HUB_OFFLINE=1 TRANSFORMERS_OFFLINE=1
rm -rf "$W" && mkdir -p "$W"
$P -c "from proact.training.fixtures import write_tiny_corpus as w; w('$W/data/synthdyad','audio',n_train=20,n_val=4,seed=0); w('$W/data/synthdyad_text','text',n_train=12,n_val=4,seed=1)"
B="debug=fast_dev paths.data_dir=$W/data threads=1 prepare_missing_data=false trainer.max_steps=50 trainer.val_check_interval=50 trainer.limit_val_batches=1.0 model.decay=none"
for s in $seeds; do
  $P -m proact.train $B seed=$s initial_validation=true hydra.run.dir=$W/one_s$s > $W/one_s$s.log 2>&1
  $P -m proact.train $B seed=$s trainer=ddp_cpu shrink.batch_size=2 hydra.run.dir=$W/two_s$s > $W/two_s$s.log 2>&1
done
$P - "$W" $seeds <<'PY'
import json, sys
from proact.training.validation import run_val_loss
w, seeds = sys.argv[1], sys.argv[2:]
print("seed  initial  1-process  2-process  rel.diff  fit_s(1p)  fit_s(2p)")
for s in seeds:
    one, two = f"{w}/one_s{s}", f"{w}/two_s{s}"
    r1, r2 = (json.load(open(f"{d}/results.json")) for d in (one, two))
    l1, l2 = run_val_loss(one, 4), run_val_loss(two, 4)
    print(f"{s:>4}  {r1['val_loss_initial']:.4f}  {l1:.4f}     {l2:.4f}     {100*abs(l2-l1)/l1:5.2f} %   "
          f"{r1['fit_seconds']:.1f}       {r2['fit_seconds']:.1f}")
PY
