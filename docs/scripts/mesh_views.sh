#!/usr/bin/env bash
# Training views of ../shared/train_meshes, split by mesh: one mesh of each category that has three or
# more goes to val (named below), the rest to train. The camera recipe is `scarp data synth`'s (range
# noise, dropped and flying pixels, strays) and each view sees its mesh stretched (--stretch 1.3).
# About ${TRAIN_VIEWS:-700} training views per category, fewer per mesh where a category has more meshes.
# Quaternius and Kenney meshes are y-up but the Realistic Car Pack; the bigym groceries and the LIBERO
# mug are y-up too (their long or round axis is y in the file). Fronts (+x) were checked in pictures:
# the Kenney chairs face +y, the Quaternius boats, cars and the small plane -y, and are turned to +x.
# Writes $OUT/<split>/<category> (OUT=data/meshes by default) for the CATEGORIES given (default: all);
# SEED (default 1) draws the poses, DEFORM (default 0) bends each view's mesh (`--deform`).
set -euo pipefail
shared=${SHARED:-../shared}
out=${OUT:-data/meshes}
train_views=${TRAIN_VIEWS:-700}
val="bottle/urdfmodels_glue_2.ply car/quaternius_basic_taxi.ply car/quaternius_realistic_normalcar2.ply"
val+=" chair/quaternius_2017_chairhandle.ply watercraft/quaternius_lifeboat.ply"
links=$out/links
rm -rf "$links"
for c in bottle bowl can car chair mug plane watercraft; do
  mkdir -p "$links/train/$c" "$links/val/$c"
  for mesh in "$shared/train_meshes/$c"/*.ply; do
    split=train
    case " $val " in *" $c/$(basename "$mesh") "*) split=val ;; esac
    ln -s "$(realpath "$mesh")" "$links/$split/$c/"
  done
done
for split in train val; do
  for c in ${CATEGORIES:-bottle bowl can car chair mug plane watercraft}; do
    n=$(ls "$links/$split/$c" | wc -l)
    [ "$n" -gt 0 ] || continue
    views=$(( (train_views + n - 1) / n ))
    [ "$split" = val ] && views=40
    scarp data from-meshes "$links/$split/$c" --category $c --out $out/$split/$c --split $split \
      --views $views --seed ${SEED:-1} --noise 0.003 --dropout 0.1 --flying 0.2 --stray 0.03 --stretch 1.3 --deform ${DEFORM:-0} \
      --y-up 'quaternius_basic_*' --y-up 'quaternius_transport_*' --y-up 'quaternius_small_*' \
      --y-up 'quaternius_2017_*' --y-up 'quaternius_boat*' --y-up 'quaternius_lifeboat*' --y-up 'kenney_*' \
      --y-up 'bigym_*' --y-up 'libero_*' --turn 'kenney_*=-90' --turn 'quaternius_boat*=90' \
      --turn 'quaternius_lifeboat*=90' --turn 'quaternius_small_plane*=90' \
      --turn 'quaternius_basic_*=90' --turn 'quaternius_realistic_*=90' --turn 'quaternius_transport_*=90' \
      --workers 1 --overwrite
  done
done
