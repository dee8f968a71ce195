#!/bin/sh
# Draws docs/figures/readme_mug.png: the README's main job beside the truth. Run from the repository root.
set -e
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The network's points alone: by default `scarp complete` also writes the observed points after them.
scarp complete examples/mug_partial.ply -o "$work/completed.ply" --completion-only
scarp render "examples/mug_partial.ply+$work/completed.ply" "examples/mug_partial.ply+examples/mug_full.ply" \
    --grid 2 --titles "scarp complete (red),true full mug (red)" --point-size 1.5 -o docs/figures/readme_mug.png
