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
  out=/work/runs/scale-study/$label
  if [ -f $out.done ]; then continue; fi
  extra=""; [ "$episodes" != 0 ] && extra="--episodes $episodes"
  [ "$skip" != 0 ] && extra="$extra --skip-episodes $skip"
  echo "=== $(date -u +%FT%TZ) train $label"
  $B train $A --dataset $X/data/dg/train/lerobot-v3 --policy keypoints --steps $steps --batch 64 --seed $seed --threads 2 --quiet --out $out $extra || exit 1
  eval_row "$label" $out dg-test 10
  touch $out.done
done <<'L'
dg-d100to199-seed0 100 100 0 10000
dg-d100to199-seed1 100 100 1 10000
L
echo "=== $(date -u +%FT%TZ) scale study done"
