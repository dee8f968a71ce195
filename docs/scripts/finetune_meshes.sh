#!/usr/bin/env bash
# Fine-tune shipped SCARP weights on generated views mixed with views of ../shared/train_meshes
# (docs/scripts/mesh_views.sh), keeping the weights of the best validation (generated and mesh val
# views together), then score them on the generated test split as the cards are scored.
# Usage: [MESHES=data/meshes1400] [CPU=60] docs/scripts/finetune_meshes.sh CATEGORY...; writes runs/<c>_meshes
# and runs/<c>_meshes/test.json. Generated data: `scarp data synth --category <c> --n 2000 --seed 0`.
set -euo pipefail
meshes=${MESHES:-data/meshes1400}
for c in "$@"; do
  mix=()
  for split in train val; do [ -d "$meshes/$split/$c" ] && mix+=(--mix "$meshes/$split/$c"); done
  OMP_NUM_THREADS=1 scarp train --category $c --data data/$c "${mix[@]}" --out runs/${c}_meshes \
    --init weights/$c.json --lr ${LR:-3e-4} --keep-best --val-every 100 --val-samples 0 \
    --cpu-minutes ${CPU:-60} --max-minutes 120 > runs/${c}_meshes.log 2>&1
  scarp eval --model runs/${c}_meshes --data data/$c --limit 150 --refine --json > runs/${c}_meshes/test.json
done
