#!/usr/bin/env bash
# The shipped classifier fine-tuned on generated views mixed with views of ../shared/train_meshes
# (docs/scripts/mesh_views.sh), then its confusion on the generated test views and the pipeline's on
# the real views of the shared protocol (docs/scripts/score_views.py).
# Generated data: `scarp data synth --category <c> --n 2000 --seed 0` (its test shapes are among the
# n=6000/20000 datasets' test shapes: a shape's split follows from its seed alone); EXTRA names
# folders of more datasets, one per category each (e.g. EXTRA=data/stretch, made with
# `scarp data synth --category <c> --n 2000 --seed 5 --stretch 1.5 --out data/stretch/<c>`). BASE names the
# folder of the generated data (default: data, i.e. data/<c>); MESHES the folders of mesh views (default:
# data/meshes; several, space-separated, all join); LR, EPOCHS and MINUTES (the wall-clock
# budget) set the fine-tune. INIT names its start (default weights/classifier.json; empty: a new
# classifier), CONTEXT=1 gives a new one the neighbourhood context (`--context`), GRAPH its graph layers
# (`--graph`, space-separated, e.g. GRAPH=1), INPUT_POINTS its input size (`--input-points`, default
# 256). The shipped classifier: `BASE=data/cls EXTRA="data/cls_wide data/cls_wide2 data/cls_wide2b" INIT=
# CONTEXT=1 LR=1e-3 EPOCHS=30 MINUTES=60 RUN=runs/cls_w2b`, with data/cls_wide made by `--n 2000 --seed 5
# --families wide --deform 0.05`, data/cls_wide2 and data/cls_wide2b by `--n 2000 --seed 7` and `--seed 9`
# `--families wide2 --deform 0.05` (docs/results.md, "Category detection").
set -euo pipefail
run=${RUN:-runs/classifier_meshes}
base=${BASE:-data}
data=()
for c in bowl bottle can mug basket plane car chair watercraft; do
  data+=(--data "$base/$c")
  for extra in ${EXTRA:-}; do data+=(--data "$extra/$c"); done
done
for meshes in ${MESHES:-data/meshes}; do
  for split in train val; do
    for folder in $meshes/$split/*; do data+=(--data "$folder"); done
  done
done
init=${INIT-weights/classifier.json}
[ -n "$init" ] && data+=(--init "$init")
[ "${CONTEXT:-0}" = 1 ] && data+=(--context)
for layer in ${GRAPH:-}; do data+=(--graph "$layer"); done
scarp train-classifier "${data[@]}" --out "$run" --lr "${LR:-3e-4}" \
  --epochs "${EPOCHS:-10}" --per-category 0 --max-minutes "${MINUTES:-30}" --stretch "${STRETCH:-1}" \
  --input-points "${INPUT_POINTS:-256}"
test=()
for c in bowl bottle can mug basket plane car chair watercraft; do test+=(--data "$base/$c"); done
scarp eval-classifier --model "$run" "${test[@]}" --json > "$run/test.json"
