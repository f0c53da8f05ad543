#!/bin/bash
# Training seeds of DG's data-scale rows at --replan 50: policies retrained
# with other seeds on the experiment's DG data, evaluated on its dg-test
# suite as extra rows of its table (resumable per row):
#   seed-study.sh DEFORMGEN ASSETS RUN
set -u
B=$1
A="--assets $2"
X=$3
. "$(dirname "$0")/../rope-n200/eval_row.sh"
# label episodes(0: all) seed
while read -r label episodes seed; do
  extra=""; [ "$episodes" != 0 ] && extra="--episodes $episodes"
  study_row "$label" $X/seed-study/$label 50 \
    --dataset $X/data/dg/train/lerobot-v3 --steps 10000 --seed $seed $extra
done <<'L'
dg-n50-seed1 50 1
dg-n50-seed2 50 2
dg-seed1 0 1
dg-n100-seed1 100 1
dg-seed2 0 2
L
echo "=== $(date -u +%FT%TZ) seed study done"
