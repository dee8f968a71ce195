#!/usr/bin/env bash
# Upright views of the five tabletop categories for the grasp error (a robot meets its objects so);
# 400 samples give 40 or so test records each.
set -euo pipefail
for c in bowl bottle can mug basket; do
  [ -f data/${c}_tabletop/meta.json ] || scarp data synth --category $c --n 400 --pose tabletop --out data/${c}_tabletop --workers 1
done
