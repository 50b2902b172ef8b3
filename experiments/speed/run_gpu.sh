#!/usr/bin/env bash
# Whole generator GPU benchmark in one call: paper and small presets, bf16, batch 1,
# 50 Euler steps vs DDIM-200, with/without ControlNet, CUDA-graph replay (eager as reference).
# Usage (from the repository root, on a machine with a CUDA GPU):
#   bash experiments/speed/run_gpu.sh [extra key=value overrides]
# Writes outputs/speed/generator_gpu_<preset>/results.json + REPORT.md and prints a short table.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-python}
[ -x .venv/bin/python ] && PY=${PYTHON:-.venv/bin/python}
OUT=${OUT_ROOT:-outputs/speed}
mkdir -p "$OUT"
for preset in paper small; do
  "$PY" -m proact.eval speed suite=generator preset="$preset" device=cuda dtype=bf16 steps=50 ddim_steps=200 \
    cuda_graphs=true eager_reference=true repeats=20 warmup=3 threads=4 progress=false \
    out_dir="$OUT/generator_gpu_$preset" "$@" > "$OUT/generator_gpu_$preset.log" 2>&1 \
    || { echo "preset $preset failed:"; tail -30 "$OUT/generator_gpu_$preset.log"; exit 1; }
done
"$PY" - "$OUT" <<'PYEOF'
import json, sys
from pathlib import Path
root = Path(sys.argv[1])
print("| preset | variant | solver-steps | mode | ms/chunk | T_gen/T_motion |")
print("|---|---|---|---|---|---|")
for preset in ("paper", "small"):
    doc = json.loads((root / f"generator_gpu_{preset}" / "results.json").read_text())
    for r in doc["result"]["rows"]:
        print(f"| {preset} | {r['variant']} | {r['solver']}-{r['steps']} | {r['mode']} | {r['median_ms']:.2f} | {r['rtf']:.4f} |")
    s = doc["result"]["summary"]
    print(f"| {preset} | FM vs DDIM speedup {s['bf16.fm_vs_ddim_speedup']:.2f}x, ControlNet overhead "
          f"{s['bf16.controlnet_overhead']:.2f}x on {s.get('gpu', '?')} | | | | |")
PYEOF
