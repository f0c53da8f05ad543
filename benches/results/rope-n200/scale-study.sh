#!/bin/bash
# Data-scale study: why DG on its first 100 demonstrations beats DG on all
# 200. Policies trained on a window of the DG data run's episodes (or with
# more steps), evaluated on the experiment's dg-test suite as extra rows of
# its table (resumable per row).
set -u
B=/work/runs-bin2/deformgen
A="--assets /work/runs-bin/assets"
X=/work/runs/rope-table
. "$(dirname "$0")/eval_row.sh"
# label skip episodes(0: all) seed steps
while read -r label skip episodes seed steps; do
  extra=""; [ "$episodes" != 0 ] && extra="--episodes $episodes"
  [ "$skip" != 0 ] && extra="$extra --skip-episodes $skip"
  study_row "$label" /work/runs/scale-study/$label 10 \
    --dataset $X/data/dg/train/lerobot-v3 --steps $steps --seed $seed $extra
done <<'L'
dg-d100to199-seed0 100 100 0 10000
dg-d100to199-seed1 100 100 1 10000
L
echo "=== $(date -u +%FT%TZ) scale study done"
