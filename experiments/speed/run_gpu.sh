#!/usr/bin/env bash
# The generator GPU benchmark in one call (about 2-3 minutes on an H100, well inside 5 minutes
# of device time): the paper preset (with the like-for-like paper rows: window 150, overlap 30,
# full prefix attention) and the small preset, bf16, batch 1, 50 Euler steps vs DDIM-200,
# audio-only / ControlNet / guided. Every row is StreamingGenerator.step: its own CUDA-graph
# replay (each variant checked against eager when its graph is built), eager rows beside it.
#
# Usage (repository root, a machine with a CUDA GPU):
#   bash experiments/speed/run_gpu.sh [extra key=value overrides for both presets]
# Writes $OUT_ROOT/generator_gpu_<preset>/results.json + REPORT.md (OUT_ROOT defaults to
# outputs/speed) and prints: preset, dtype, targets and verdicts, torch/CUDA/driver versions,
# each row's median wall and CUDA-event time and its per-round spread (from results.json).
#
# Dependencies: the suite imports only torch, numpy and tqdm beside the standard library, all
# in the device image (its package list comes with the device machine), and runs from the
# checkout (python -m, no install). A pure-Python package the image lacks travels as a wheel:
# here, in the repository root,
#   echo /.whl/ >> .git/info/exclude
#   python3 -m pip download --no-deps --only-binary=:all: --python-version 3.12 \
#     --implementation cp --platform manylinux2014_x86_64 -d .whl NAME==VERSION
# (a pure-Python wheel is py3-none-any and matches any platform), then name .whl in the run's
# carry and start the command with
#   python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site .whl/*.whl \
#     && export PYTHONPATH=/tmp/site:$PYTHONPATH
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PYTHON:-python}
[ -x .venv/bin/python ] && PY=${PYTHON:-.venv/bin/python}
OUT=${OUT_ROOT:-outputs/speed}
mkdir -p "$OUT"
DRIVER=$(nvidia-smi --query-gpu=driver_version --format=csv,noheader 2>/dev/null | head -1 || true)
for preset in paper small; do
  paper_row=false
  [ "$preset" = paper ] && paper_row=true
  "$PY" -m proact.eval speed suite=generator preset="$preset" device=cuda dtype=bf16 steps=50 ddim_steps=200 \
    cuda_graphs=true eager_reference=true repeats=12 rounds=3 warmup=2 switch_warmup=1 threads=4 progress=false \
    paper_row="$paper_row" out_dir="$OUT/generator_gpu_$preset" "$@" > "$OUT/generator_gpu_$preset.log" 2>&1 \
    || { echo "preset $preset failed:"; tail -30 "$OUT/generator_gpu_$preset.log"; exit 1; }
done
DRIVER="$DRIVER" "$PY" - "$OUT" <<'PYEOF'
import json, os, sys
from pathlib import Path

root = Path(sys.argv[1])
first = True
for preset in ("paper", "small"):
    doc = json.loads((root / f"generator_gpu_{preset}" / "results.json").read_text())
    res, s, cfg = doc["result"], doc["result"]["summary"], doc["config"]
    if first:
        print(f"GPU {s.get('gpu')}; torch {s.get('torch')}, CUDA runtime {s.get('cuda_runtime')}, "
              f"driver {os.environ.get('DRIVER') or '?'}")
        first = False
    dtypes = cfg["dtype"] if isinstance(cfg["dtype"], list) else [cfg["dtype"]]
    for d in dtypes:
        print(f"\n## preset {s['preset']}, dtype {d}, batch {cfg['batch']}, window {cfg['window']} / overlap "
              f"{cfg['overlap']}, {cfg['steps']} Euler steps vs DDIM-{cfg['ddim_steps']}")
        verdict = lambda k: "yes" if s.get(f"{d}.{k}") else "NO"  # noqa: E731
        print(f"targets: audio-only <= {s['target_ms_audio_gpu']:g} ms: {s[f'{d}.ms_audio']:.2f} ms "
              f"-> {verdict('meets_ms_audio_gpu')}; ControlNet <= {s['target_ms_controlnet_gpu']:g} ms: "
              f"{s[f'{d}.ms_controlnet']:.2f} ms -> {verdict('meets_ms_controlnet_gpu')}; overhead <= "
              f"{s['target_cn_overhead_gpu']:g}x: {s[f'{d}.controlnet_overhead']:.2f}x -> "
              f"{verdict('meets_cn_overhead_gpu')}; FM vs DDIM >= {s['target_fm_vs_ddim']:g}x: "
              f"{s[f'{d}.fm_vs_ddim_speedup']:.2f}x -> {verdict('meets_fm_vs_ddim')}")
        print("(the GPU targets are set for an H100 and the paper preset: the released size, 6 x 512, 46.7 M)")
        if f"{d}.graphs_built" in s:
            print(f"graphs built {s[f'{d}.graphs_built']}, largest graph-vs-eager difference at build "
                  f"{s[f'{d}.graph_vs_eager_max_abs']}")
        if f"{d}.paper_like_ms_audio" in s:
            print(f"paper-like (window {cfg['paper_window']}, overlap {cfg['paper_overlap']}, full prefix attention): "
                  f"{s[f'{d}.paper_like_ms_audio']:.1f} / {s[f'{d}.paper_like_ms_controlnet']:.1f} ms vs the paper's "
                  f"{s[f'{d}.paper_rtx4090_ms_audio']:g} / {s[f'{d}.paper_rtx4090_ms_controlnet']:g} ms on an RTX 4090")
        print("| setting | variant | solver-steps | mode | wall ms | GPU ms | T_gen/T_motion | per-round wall ms (min-max) |")
        print("|---|---|---|---|---|---|---|---|")
        for r in res["rows"]:
            if r["dtype"] != d:
                continue
            gpu = r.get("median_gpu_ms")
            rm = r.get("round_ms") or [r["median_ms"]]
            print(f"| {r['setting']} | {r['variant']} | {r['solver']}-{r['steps']} | {r['mode']} | {r['median_ms']:.2f} | "
                  f"{'-' if gpu is None else f'{gpu:.2f}'} | {r['rtf']:.4f} | {min(rm):.2f}-{max(rm):.2f} |")
PYEOF
