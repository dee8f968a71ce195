#!/usr/bin/env bash
# Ship each fine-tuned category whose evaluation (docs/scripts/eval_nine.sh) is complete, as float16.
# Usage: docs/scripts/export_nine.sh [CATEGORY...]
set -euo pipefail
for c in ${*:-bowl bottle can basket plane car chair watercraft}; do
  evals=(--eval runs/eval/nine/$c.json)
  for corrupt in none outliers table; do
    [ -s runs/eval/nine/real_${c}_$corrupt.json ] && evals+=(--eval runs/eval/nine/real_${c}_$corrupt.json)
  done
  [ -s runs/eval/nine/$c.json ] && scarp export runs/$c "${evals[@]}" --out weights
done
