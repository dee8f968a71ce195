#!/usr/bin/env bash
# The classifier of `--scene` (weights/classifier_scene): the classifier of `--category auto`
# (weights/classifier.json) fine-tuned on its own training data (generated views of the nine, base,
# wide and wide2 recipes, and the views of ../shared/train_meshes, docs/scripts/train_classifier_meshes.sh)
# and on the pieces that the scene segmentation cuts from generated tabletop scenes (`scarp data
# scene-pieces`): 700 scenes of generated training shapes of the base generators, 600 whose shapes are
# half drawn from the extra families (300 `--families wide`, 300 `wide2`: deep bowls, ramekins, flat
# bottles, tins...) and 300 of the training meshes of ../shared/train_meshes (data/meshes/links/train,
# docs/scripts/mesh_views.sh). At most PER views of
# each dataset, drawn once, so that a folder of pieces weighs about as much as one of views. Then scored on
# the generated test views, the real views and the validation pieces (validation shapes), and exported.
# INIT names the start (default weights/classifier.json). The shipped scene classifier (docs/scenes.md)
# is INIT=weights/classifier_scene.json, started from the one before it (8f944f61: this recipe without
# the pieces of the extra families, from weights/classifier.json).
set -euo pipefail
run=${RUN:-runs/classifier_scenes}
[ -d data/pieces ] || scarp data scene-pieces --out data/pieces --train 300 --val 40 --seed 1
[ -d data/pieces2 ] || scarp data scene-pieces --out data/pieces2 --train 400 --val 20 --seed 2
[ -d data/pieces_wide ] || scarp data scene-pieces --out data/pieces_wide --train 300 --val 30 --seed 4 --families wide
[ -d data/pieces_wide2 ] || scarp data scene-pieces --out data/pieces_wide2 --train 300 --val 30 --seed 5 --families wide2
[ -d data/mpieces ] || scarp data scene-pieces --out data/mpieces --train 300 --val 0 --seed 3 \
  --meshes data/meshes/links/train --y-up 'bigym_*' --y-up 'libero_*'
data=(); test=(); real=(); pieces=(); meshes=()
for c in bowl bottle can mug basket plane car chair watercraft; do
  for base in data/cls data/cls_wide data/cls_wide2; do data+=(--data $base/$c); done
  test+=(--data data/cls/$c)
done
for split in train val; do for folder in data/meshes/$split/*; do data+=(--data "$folder"); done; done
for c in bowl bottle can mug basket; do
  for folder in data/pieces data/pieces2 data/pieces_wide data/pieces_wide2; do pieces+=(--data $folder/$c); done
done
for c in bowl bottle can mug; do meshes+=(--data data/mpieces/$c); done
for c in bowl bottle can mug plane car chair watercraft; do real+=(--data data/real/$c); done
scarp train-classifier "${data[@]}" "${pieces[@]}" "${meshes[@]}" --init "${INIT:-weights/classifier.json}" --out "$run" --lr 3e-4 \
  --epochs 8 --per-category "${PER:-800}" --max-minutes 40
scarp eval-classifier --model "$run" "${test[@]}" --json > "$run/test.json"
scarp eval-classifier --model "$run" "${real[@]}" --json > "$run/real.json"
scarp eval-classifier --model "$run" "${pieces[@]}" --split val --json > "$run/pieces.json"
scarp export "$run" --eval "$run/test.json" --eval "$run/real.json" --eval "$run/pieces.json" --out weights \
  --name classifier_scene
