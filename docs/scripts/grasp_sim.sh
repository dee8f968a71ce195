#!/usr/bin/env bash
# Grasps in physics (scarp grasp-eval --sim, needs scarp[sim]): the generated tabletop test split of the
# five tabletop categories, then upright views of the real tabletop meshes of ../shared/real_objects
# (10 clean ray-cast views per mesh, seed 0; y-up meshes as in real_views.sh). Writes JSON lines to
# runs/sim/. Convex pieces are cached in $SCARP_CACHE/convex (~/.cache/scarp/convex).
set -euo pipefail
shared=${SHARED:-../shared}
sh docs/scripts/grasp_data.sh
mkdir -p runs/sim
scarp grasp-eval --sim --json $(for c in bowl bottle can mug basket; do echo --data data/${c}_tabletop; done) \
  > runs/sim/tabletop.jsonl
for c in bottle bowl can mug; do
  y_up=(--y-up 'quaternius_*' --y-up 'kenney_*')
  [ "$c" = bottle ] && y_up+=(--y-up bigym_wine_bottle.ply --y-up urdfmodels_shampoo.ply)
  [ -f data/real_tabletop/$c/meta.json ] || scarp data from-meshes "$shared/real_objects/$c" --category $c \
    --out data/real_tabletop/$c --views 10 --seed 0 --pose tabletop --workers 1 "${y_up[@]}"
done
scarp grasp-eval --sim --json $(for c in bottle bowl can mug; do echo --data data/real_tabletop/$c; done) \
  > runs/sim/real_tabletop.jsonl
