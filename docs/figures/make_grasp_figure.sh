#!/bin/sh
# Draws docs/figures/grasps_partial.png and grasps_completed.png: the best five grasps proposed on the
# README's partial mug, and on its completion followed by the scan (what scarp complete writes).
# Run from the repository root.
set -e
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp examples/mug_partial.ply "$work/scan.ply"
scarp grasp "$work/scan.ply"
scarp grasp "$work/scan.ply" --complete -o "$work/completed.grasps.json"
scarp complete "$work/scan.ply"   # the points the grasps were proposed on: the completion, then the scan
scarp render "$work/scan.ply" --grasps "$work/scan.grasps.json" --point-size 1.5 -o docs/figures/grasps_partial.png
scarp render "$work/scan.ply" "$work/scan.completed.ply" --grasps "$work/completed.grasps.json" --point-size 1.5 \
    -o docs/figures/grasps_completed.png
