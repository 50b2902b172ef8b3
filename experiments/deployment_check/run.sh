#!/usr/bin/env bash
# The runtime targets (issue: dual-system runtime): a 10-minute recorded synthdyad session
# through both systems into the simulated G1, small preset, CPU.
#   bash experiments/deployment_check/run.sh [backbone model.pt] [controlnet model.pt]
set -euo pipefail
cd "$(dirname "$0")/../.."
BB=${1:-outputs/demo/train_backbone/model.pt}
CN=${2:-outputs/demo/train_controlnet/model.pt}
PY=${PY:-.venv/bin/python}
OUT=outputs/experiments/deployment_check
$PY -m proact.runtime make-session out=$OUT/session_600s seconds=600 seed=0
# replayed schedule (measured compute, real-time deadlines), as fast as the machine allows
$PY -m proact.runtime check session=$OUT/session_600s ckpt=$BB controlnet=$CN cognitive=heuristic \
    clock=fast render=false out=$OUT/fast || true
# the same session on the wall clock (10 minutes), every loop live and concurrent
$PY -m proact.runtime check session=$OUT/session_600s ckpt=$BB controlnet=$CN cognitive=heuristic \
    clock=wall render=false out=$OUT/wall || true
