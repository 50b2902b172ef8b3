#!/bin/bash
# One ControlNet recipe of the recipe study: train it (800 steps, the demo's CPU recipe) on a
# frozen backbone, then score its text control with `python -m proact.eval motion` (3 sampling
# seeds, MAX_TEXT_CLIPS held-out clips (32; the text test and val splits have 64 each), unguided) on
# the split TEXT_SPLIT (test; val to choose a recipe) and print one line. A second call with the
# other split reuses the trained model.
#   DATA=<data dir with synthdyad/, synthdyad_text/> FGD_AE=<model.pt> RETRIEVAL=<model.pt> \
#   BACKBONE=<backbone model.pt> OUT=<folder> [SEED=0] [MAX_TEXT_CLIPS=32] [TEXT_SPLIT=test] \
#   cn_study.sh NAME [training overrides...]
set -euo pipefail
cd "$(dirname "$0")/../../../.."
NAME=$1; shift
O=$OUT/$NAME
mkdir -p "$O"
if [ ! -f "$O/run/model.pt" ]; then
  /usr/bin/time -f "%U %S %e" -o "$O/train_time.txt" .venv/bin/python -m proact.train stage=controlnet \
    backbone_ckpt="$BACKBONE" paths.data_dir="$DATA" hydra.run.dir="$O/run" seed="${SEED:-0}" \
    trainer.enable_progress_bar=false callbacks.progress_bar=null callbacks.render_samples=null "$@" > "$O/train.log" 2>&1
fi
SPLIT=${TEXT_SPLIT:-test}
EV=$O/eval$([ "$SPLIT" = test ] || echo "_$SPLIT")
.venv/bin/python -m proact.eval motion ckpt="$BACKBONE" controlnet="$O/run/model.pt" fgd_ae="$FGD_AE" \
  data="$DATA/synthdyad" text_data="$DATA/synthdyad_text" retrieval="$RETRIEVAL" max_clips=2 baselines=false \
  seeds=3 max_text_clips="${MAX_TEXT_CLIPS:-32}" text_split="$SPLIT" plot=false n_samples=0 progress=false \
  out="$EV" > "$EV.log" 2>&1
.venv/bin/python -c "
import json, sys
d = json.load(open(sys.argv[1])); t = d['systems']['controlnet']['text']; g = t['gesture_acc']
print(sys.argv[2], d['text']['split'], 'gesture accuracy', g['per_seed'], round(g['mean'], 3),
      'probe', round(d['text']['text_probe']['accuracy'], 3),
      'speed / accel. x GT', round(t['speed_ratio']['mean'], 2), round(t['accel_ratio']['mean'], 2))
" "$EV/results.json" "$NAME"
