#!/usr/bin/env bash
# ProActBench ablation (the paper's Table 3): record every condition once against a model,
# then everything can be replayed and rescored offline.
#   PROACT_LLM_BASE_URL=http://127.0.0.1:8000/v1 PROACT_LLM_MODEL=NAME bash experiments/proactbench_ablation/run.sh
# Without PROACT_LLM_MODEL only the model-free rows run (behavioral_only, heuristic).
set -euo pipefail
OUT=${OUT:-outputs/proactbench/table3}
CAS=${CAS:-outputs/cassettes/table3}
PY=${PY:-python}
if [[ -n "${PROACT_LLM_MODEL:-}" ]]; then
  # one command, four rows; cycle_s=measured puts each cycle's real latency on the virtual clock
  $PY -m proact.bench proactbench conditions=full,no_motivation,direct_llm,behavioral_only,no_encoder,heuristic \
      llm=openai cassette="$CAS" cassette_mode=replay cycle_s=measured repeats=3 out="$OUT"
else
  $PY -m proact.bench proactbench conditions=behavioral_only,heuristic llm=none repeats=3 out="$OUT"
fi
