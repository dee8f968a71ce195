#!/usr/bin/env bash
# The classifier of `--scene` (weights/classifier_scene): the classifier of `--category auto`
# (weights/classifier.json) fine-tuned on its own training data (generated views of the nine, base,
# wide and wide2 recipes, and the views of ../shared/train_meshes, docs/scripts/train_classifier_meshes.sh)
# and on the pieces that the scene segmentation cuts from generated tabletop scenes (`scarp data
# scene-pieces`): 700 scenes of generated training shapes and 300 of the training meshes of
# ../shared/train_meshes (data/meshes/links/train, docs/scripts/mesh_views.sh). At most PER views of
# each dataset, drawn once, so that a folder of pieces weighs about as much as one of views. Then scored on
# the generated test views, the real views and the validation pieces (validation shapes), and exported.
set -euo pipefail
run=${RUN:-runs/classifier_scenes}
[ -d data/pieces ] || scarp data scene-pieces --out data/pieces --train 300 --val 40 --seed 1
[ -d data/pieces2 ] || scarp data scene-pieces --out data/pieces2 --train 400 --val 20 --seed 2
[ -d data/mpieces ] || scarp data scene-pieces --out data/mpieces --train 300 --val 0 --seed 3 \
  --meshes data/meshes/links/train --y-up 'bigym_*' --y-up 'libero_*'
data=(); test=(); real=(); pieces=(); meshes=()
for c in bowl bottle can mug basket plane car chair watercraft; do
  for base in data/cls data/cls_wide data/cls_wide2; do data+=(--data $base/$c); done
  test+=(--data data/cls/$c)
done
for split in train val; do for folder in data/meshes/$split/*; do data+=(--data "$folder"); done; done
for c in bowl bottle can mug basket; do pieces+=(--data data/pieces/$c --data data/pieces2/$c); done
for c in bowl bottle can mug; do meshes+=(--data data/mpieces/$c); done
for c in bowl bottle can mug plane car chair watercraft; do real+=(--data data/real/$c); done
scarp train-classifier "${data[@]}" "${pieces[@]}" "${meshes[@]}" --init weights/classifier.json --out "$run" --lr 3e-4 \
  --epochs 8 --per-category "${PER:-800}" --max-minutes 40
scarp eval-classifier --model "$run" "${test[@]}" --json > "$run/test.json"
scarp eval-classifier --model "$run" "${real[@]}" --json > "$run/real.json"
scarp eval-classifier --model "$run" "${pieces[@]}" --split val --json > "$run/pieces.json"
scarp export "$run" --eval "$run/test.json" --eval "$run/real.json" --eval "$run/pieces.json" --out weights \
  --name classifier_scene
