#!/usr/bin/env bash
# Table II: SCARP for mug and its three ablations, each trained from random initialisation for
# MINUTES on one core, two side by side, then scored on the first 150 test records of data/mug.
# Usage: docs/scripts/ablation_mug.sh MINUTES; writes runs/ablation/<name> and runs/eval/ablation/<name>.json.
set -euo pipefail
minutes=${1:?minutes per run}
export OMP_NUM_THREADS=1
mkdir -p runs/ablation runs/eval/ablation
run() {  # name, then the flags of `scarp train`
  local name=$1; shift
  scarp train --category mug --data data/mug --out runs/ablation/$name --max-minutes $minutes "$@" \
    > runs/ablation/$name.log 2>&1
  scarp eval --model runs/ablation/$name --data data/mug --limit 150 --refine --json > runs/eval/ablation/$name.json
}
run full & run no_sc --target partial & wait
run no_tfn --features shape & run no_pointnet --features pose & wait
