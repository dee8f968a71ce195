#!/usr/bin/env bash
# Fine-tune SCARP weights on the wide recipe (half of its shapes from the extra families of
# docs/data.md, all deformed) mixed with the base recipe and views of ../shared/train_meshes
# (docs/scripts/mesh_views.sh, in data/meshes), keeping the weights of the best validation (the
# three val sets together), then score them on the generated test split as the cards are scored.
# Usage: [CPU=75] [LR=3e-4] docs/scripts/finetune_wide.sh CATEGORY INIT
#   INIT: weights/<c>.json or a run folder; writes runs/<c>_mix and runs/<c>_mix/test.json.
# The shipped bottle: `docs/scripts/finetune_wide.sh bottle weights/bottle.json`. The shipped chair
# began as a run on the wide recipe and mesh views alone (docs/results.md), then
# `LR=1.5e-4 docs/scripts/finetune_wide.sh chair runs/chair_wide`.
set -euo pipefail
c=$1
init=$2
[ -d data/wide/$c ] || scarp data synth --category $c --n 4000 --seed 0 --families wide --deform 0.05 --out data/wide/$c
[ -d data/base6k/$c ] || scarp data synth --category $c --n 6000 --seed 0 --out data/base6k/$c
OMP_NUM_THREADS=1 scarp train --category $c --data data/wide/$c --mix data/base6k/$c \
  --mix data/meshes/train/$c --mix data/meshes/val/$c --init $init --out runs/${c}_mix \
  --lr ${LR:-3e-4} --keep-best --val-every 400 --val-samples 0 --cpu-minutes ${CPU:-75} \
  --max-minutes 110 > runs/${c}_mix.log 2>&1
scarp eval --model runs/${c}_mix --data data/$c --limit 150 --refine --json > runs/${c}_mix/test.json
