#!/usr/bin/env bash
# The category classifier of `--category auto`, on the generated datasets of the nine categories
# (docs/scripts/train_nine.sh), then its confusion on their test splits and on the real views.
set -euo pipefail
data=()
for c in bowl bottle can mug basket plane car chair watercraft; do data+=(--data data/$c); done
scarp train-classifier "${data[@]}" --out runs/classifier --epochs 15 --max-minutes 17 --per-category 0
scarp eval-classifier --model runs/classifier "${data[@]}" --json > runs/eval/nine/classifier_test.json
real=()
for c in bowl bottle can mug plane car chair watercraft; do real+=(--data data/real/$c); done
scarp eval-classifier --model runs/classifier "${real[@]}" --json > runs/eval/nine/classifier_real.json
