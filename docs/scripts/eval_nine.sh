#!/usr/bin/env bash
# Table I and the real-object rows: each category is scored as soon as its SCARP and (c) runs end.
# Usage: docs/scripts/eval_nine.sh [CATEGORY...]; writes runs/eval/nine/*.json.
set -euo pipefail
categories=${*:-mug bowl bottle can basket plane car chair watercraft}
mkdir -p runs/eval/nine
for c in $categories; do
  until [ -f runs/$c/model.safetensors ] && [ -f runs/${c}_pca/model.safetensors ]; do sleep 30; done
  scarp eval --model runs/$c --multistage runs/${c}_pca --data data/$c --limit 150 --refine --json \
    > runs/eval/nine/$c.json
  [ -d data/real/$c ] || continue
  for corrupt in none outliers table; do
    scarp eval --model runs/$c --multistage runs/${c}_pca --data data/real/$c --refine --corrupt $corrupt --json \
      > runs/eval/nine/real_${c}_$corrupt.json
  done
done
