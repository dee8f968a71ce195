#!/usr/bin/env bash
# Views of ../shared/real_objects for evaluation: 20 clean ray-cast views per mesh in random (SO(3))
# poses, seed 0. Quaternius and Kenney meshes are y-up but the cars (MANIFEST); two bottles lie along
# y in their files.
set -euo pipefail
shared=${SHARED:-../shared}
for c in bottle bowl can car chair mug plane watercraft; do
  y_up=()
  [ "$c" = car ] || y_up+=(--y-up 'quaternius_*' --y-up 'kenney_*')
  [ "$c" = bottle ] && y_up+=(--y-up bigym_wine_bottle.ply --y-up urdfmodels_shampoo.ply)
  scarp data from-meshes "$shared/real_objects/$c" --category $c --out data/real/$c --views 20 --seed 0 \
    --workers 1 --overwrite "${y_up[@]}"
done
