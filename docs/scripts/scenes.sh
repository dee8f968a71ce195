#!/usr/bin/env bash
# docs/scenes.md: 40 generated scenes and 20 scenes of the tabletop meshes of ../shared/real_objects
# (both seed 0), scored with and without the gravity prior; the timing of 60,000-point scenes; the picture.
set -euo pipefail
shared=${SHARED:-../shared}
mkdir -p runs/eval
[ -d data/scenes ] || scarp data scene --out data/scenes --n 40 --seed 0
[ -d data/scenes_real ] || scarp data scene --out data/scenes_real --n 20 --seed 0 --meshes "$shared/real_objects" \
  --y-up 'quaternius_*' --y-up bigym_wine_bottle.ply --y-up urdfmodels_shampoo.ply
python benchmarks/bench_scene.py --scenes data/scenes --n 40 --timing 10 --json runs/eval/scenes.json
python benchmarks/bench_scene.py --scenes data/scenes_real --n 20 --timing 0 --json runs/eval/scenes_real.json
python docs/figures/make_scene_figure.py
