#!/bin/bash
# Training-seed study: policies retrained with other seeds (or steps) on the
# same data, evaluated on the experiment's dg-test suite as extra rows of its
# table (resumable per row).
set -u
B=/work/runs-bin/deformgen
A="--assets /work/runs-bin/assets"
X=/work/runs/rope-table
. "$(dirname "$0")/eval_row.sh"
# name data-run episodes(0: all) seed steps
while read -r name run episodes seed steps; do
  label="$name-seed$seed"; [ "$steps" != 10000 ] && label="$label-steps$steps"
  extra=""; [ "$episodes" != 0 ] && extra="--episodes $episodes"
  study_row "$label" /work/runs/seed-study/$label 10 \
    --dataset $X/data/$run/train/lerobot-v3 --steps $steps --seed $seed $extra
done <<'L'
dg dg 0 1 10000
dg dg 0 2 10000
dg-n100 dg 100 1 10000
dg dg 0 0 20000
dg-star dg-star 0 1 10000
dg-n50 dg 50 1 10000
L
echo "=== $(date -u +%FT%TZ) seed study done"
