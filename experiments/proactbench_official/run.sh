#!/usr/bin/env bash
# The official ProActBench (the authors' 40 sessions) through proact, and the authors' evaluator
# on proact's export. The official file is read from where it lives (never copied here):
#   PROACT_OFFICIAL_BENCH=/path/to/proactbench_40.json bash experiments/proactbench_official/run.sh
# AUTHORS_EVAL: a folder holding the authors' scripts/benchmark.py and evaluate_predictions.py
# (from github.com/ProActRobot/ProAct-Official, tools/proactbench/scripts; not part of proact).
set -euo pipefail
OUT=${OUT:-outputs/proactbench_official}
PY=${PY:-python}
SRC=${PROACT_OFFICIAL_BENCH:-../shared/data/official_proact/proactbench_40.json}
# absolute paths: the authors' evaluator runs from its own folder
mkdir -p "$OUT" && OUT=$(cd "$OUT" && pwd) && SRC=$(cd "$(dirname "$SRC")" && pwd)/$(basename "$SRC")
$PY -m proact.bench import-official src="$SRC" out="$OUT/suite"
for clock in virtual turns; do
  $PY -m proact.bench proactbench suite=official conditions=heuristic,behavioral_only repeats=3 clock=$clock \
      out="$OUT/$clock" plots=false
  $PY -m proact.bench export-official run="$OUT/$clock" condition=heuristic out="$OUT/$clock/predictions.json"
  if [[ -n "${AUTHORS_EVAL:-}" ]]; then
    (cd "$AUTHORS_EVAL" && python3 evaluate_predictions.py "$OUT/$clock/predictions.json" \
        --data "$SRC" --output "$OUT/$clock/authors_evaluation.json")
  fi
done
$PY -m proact.bench proactbench conditions=heuristic repeats=3 out="$OUT/own_suite" plots=false
# the LLM conditions through the loopback server's scripted rule breaker (no model), export of
# enforced and raw plans, the authors' evaluator beside proact's official metrics
$PY experiments/proactbench_official/llm_conditions.py out="$OUT/llm" src="$SRC" ${AUTHORS_EVAL:+authors_eval="$AUTHORS_EVAL"}
# score-official beside the authors' evaluator on the heuristic export, an oracle and a known-answer file
if [[ -n "${AUTHORS_EVAL:-}" ]]; then
  $PY experiments/proactbench_official/score_official_agreement.py out="$OUT/agreement" src="$SRC" authors_eval="$AUTHORS_EVAL"
fi
# the replay target: official 40 x every condition x 3 trials from cassettes
$PY experiments/proactbench_ablation/replay_timing.py conditions=all suite=official out="$OUT/replay_timing"
