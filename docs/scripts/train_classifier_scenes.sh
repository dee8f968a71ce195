#!/usr/bin/env bash
# The classifier of `--scene` (weights/classifier_scene): trained on the generated views of the nine categories
# (docs/scripts/train_nine.sh) and on the pieces of 700 generated training scenes (`scarp data
# scene-pieces`, training shapes only), then scored on the test views of the nine, the real views,
# and the pieces of 40 validation scenes (validation shapes); the classifier of docs/scripts/train_classifier.sh (views
# only, the one of --category auto) is scored on the same pieces for comparison. Exported last, with
# those figures on its card.
set -euo pipefail
[ -d data/pieces ] || scarp data scene-pieces --out data/pieces --train 300 --val 40 --seed 1
[ -d data/pieces2 ] || scarp data scene-pieces --out data/pieces2 --train 400 --val 20 --seed 2
views=(); pieces=(); more=(); real=()
for c in bowl bottle can mug basket plane car chair watercraft; do views+=(--data data/$c); done
for c in bowl bottle can mug basket; do pieces+=(--data data/pieces/$c); more+=(--data data/pieces2/$c); done
for c in bowl bottle can mug plane car chair watercraft; do real+=(--data data/real/$c); done
scarp train-classifier "${views[@]}" "${pieces[@]}" "${more[@]}" --out runs/classifier_scenes --epochs 15 --max-minutes 15 \
  --per-category 2400
out=runs/eval/nine
scarp eval-classifier --model runs/classifier_scenes "${views[@]}" --json > $out/classifier_scenes_test.json
scarp eval-classifier --model runs/classifier_scenes "${real[@]}" --json > $out/classifier_scenes_real.json
scarp eval-classifier --model runs/classifier_scenes "${pieces[@]}" --split val --json > $out/classifier_scenes_pieces.json
scarp eval-classifier --model runs/classifier "${pieces[@]}" --split val --json > $out/classifier_pieces.json
scarp export runs/classifier_scenes --eval $out/classifier_scenes_test.json --eval $out/classifier_scenes_real.json \
  --eval $out/classifier_scenes_pieces.json --out weights --name classifier_scene
