#!/usr/bin/env bash
# The same-budget comparison of SCARP with baseline (c) (multi-stage, PCA frame), docs/results.md.
# Each run has MINUTES of CPU time on one thread (core-minutes, `scarp train --cpu-minutes`), SCARP
# and (c) side by side: mug from random initialisation, seeds 0 and 1; plane and chair fine-tuned
# from the seed-0 mug run of the same method. Each run's CPU time is kept in runs/same/<name>.time;
# each pair is scored on the first 150 test records with ICP, then tabulated.
# Usage: docs/scripts/same_budget.sh [MINUTES, default 30]; writes runs/same/<name> and
# runs/eval/same/<name>.json.
set -euo pipefail
minutes=${1:-30}
mkdir -p runs/same runs/eval/same
for c in mug plane chair; do
  [ -f data/$c/meta.json ] || scarp data synth --category $c --n 6000 --out data/$c
  python -c "from scarp.train.loop import cached_network_inputs as c
for s in ('train', 'val', 'test'): c('data/$c', s, 256, workers=2)"
done
export OMP_NUM_THREADS=1
train() {  # name, category, then the flags of `scarp train`
  local name=$1 c=$2; shift 2
  /usr/bin/time -f "%U %S" -o runs/same/$name.time \
    scarp train --category $c --data data/$c --out runs/same/$name --cpu-minutes $minutes --max-minutes 600 "$@" \
    > runs/same/$name.log 2>&1
}
score() {  # category, SCARP run, (c) run
  scarp eval --model runs/same/$2 --multistage runs/same/$3 --data data/$1 --limit 150 --refine --json \
    > runs/eval/same/$2.json
}
for seed in 0 1; do
  train mug_s$seed mug --seed $seed & train mug_pca_s$seed mug --baseline multistage --seed $seed & wait
  score mug mug_s$seed mug_pca_s$seed
done
for c in plane chair; do
  train $c $c --init runs/same/mug_s0 & train ${c}_pca $c --baseline multistage --init runs/same/mug_pca_s0 & wait
  score $c $c ${c}_pca
done
python docs/figures/same_budget_table.py
