#!/usr/bin/env bash
# The eight categories beside mug, fine-tuned from the shipped mug weights (SCARP) and from the
# mug (c) run (multi-stage), on the same wall-clock budget per category and method, one core each.
# Usage: docs/scripts/train_nine.sh MINUTES [CATEGORY...]
set -euo pipefail
minutes=${1:?minutes per category and method}
shift
categories=${*:-bowl bottle can basket plane car chair watercraft}
for c in $categories; do
  [ -f data/$c/meta.json ] || scarp data synth --category $c --n 6000 --out data/$c
  python -c "from scarp.train.loop import cached_network_inputs as c
for s in ('train', 'val'): c('data/$c', s, 256, workers=2)"
done
export OMP_NUM_THREADS=1
(for c in $categories; do
  scarp train --category $c --data data/$c --out runs/$c --init weights/mug.json --max-minutes $minutes > runs/$c.log 2>&1
done) &
(for c in $categories; do
  scarp train --category $c --data data/$c --out runs/${c}_pca --baseline multistage --init runs/mug_pca \
    --max-minutes $minutes > runs/${c}_pca.log 2>&1
done) &
wait
