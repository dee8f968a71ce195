#!/usr/bin/env bash
# Fine-tune shipped SCARP weights at a lower learning rate (all earlier steps ran at 1e-3), keeping the
# weights of the best validation, then score SCARP alone on the generated test split and the real views,
# as docs/scripts/eval_nine.sh does.
# Usage: [LR=1e-4] [RESUME=1] docs/scripts/finetune_nine.sh MINUTES CATEGORY...; writes runs/<c> and
# runs/eval/new/*.json. RESUME=1 continues runs/<c> for MINUTES more instead of starting it.
set -euo pipefail
minutes=${1:?minutes per category}
shift
mkdir -p runs/eval/new
for c in "$@"; do
  [ -f data/$c/meta.json ] || scarp data synth --category $c --n 6000 --out data/$c
  if [ -n "${RESUME:-}" ]; then
    OMP_NUM_THREADS=1 scarp train --category $c --data data/$c --out runs/$c --resume --max-minutes $minutes \
      >> runs/${c}_ft.log 2>&1
  else
    OMP_NUM_THREADS=1 scarp train --category $c --data data/$c --out runs/$c --init weights/$c.json \
      --lr ${LR:-3e-4} --keep-best --val-every 100 --max-minutes $minutes > runs/${c}_ft.log 2>&1
  fi
  scarp eval --model runs/$c --data data/$c --limit 150 --refine --json > runs/eval/new/$c.json
  [ -d data/real/$c ] || continue
  for corrupt in none outliers table; do
    scarp eval --model runs/$c --data data/real/$c --refine --corrupt $corrupt --json \
      > runs/eval/new/real_${c}_$corrupt.json
  done
done
