#!/usr/bin/env bash
# Baseline (b), naive, for plane, bowl and mug: from random initialisation (no naive model exists to
# start from), MINUTES each on one core, then scored on the same test views as Table I.
set -euo pipefail
minutes=${1:?minutes per category}
export OMP_NUM_THREADS=1
for c in mug bowl plane; do
  scarp train --category $c --data data/$c --out runs/${c}_naive --baseline naive --max-minutes $minutes > runs/${c}_naive.log 2>&1
  until [ -f runs/$c/model.safetensors ]; do sleep 30; done   # SCARP's run, from train_nine.sh
  scarp eval --model runs/$c --naive runs/${c}_naive --data data/$c --limit 150 --refine --json > runs/eval/nine/${c}_naive.json
done
