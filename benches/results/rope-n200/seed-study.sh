#!/bin/bash
# Training-seed study: policies retrained with other seeds (or steps) on the
# same data, evaluated on the experiment's dg-test suite as extra rows of its
# table (resumable per row).
set -u
B=/work/runs-bin/deformgen
A="--assets /work/runs-bin/assets"
X=/work/runs/rope-table
# name data-run episodes(0: all) seed steps
while read -r name run episodes seed steps; do
  label="$name-seed$seed"; [ "$steps" != 10000 ] && label="$label-steps$steps"
  out=/work/runs/seed-study/$label
  if [ -f $out.done ]; then continue; fi
  extra=""; [ "$episodes" != 0 ] && extra="--episodes $episodes"
  echo "=== $(date -u +%FT%TZ) train $label"
  $B train $A --dataset $X/data/$run/train/lerobot-v3 --policy keypoints --steps $steps --batch 64 --seed $seed --threads 2 --quiet --out $out $extra || exit 1
  svc=deformgen/seed-study/$label
  $B policy serve $A --checkpoint $out --service $svc --replan 10 > $out.serve.log 2>&1 &
  spid=$!
  sleep 5
  echo "=== $(date -u +%FT%TZ) eval $label"
  $B experiment eval $A --suite $X/suites/dg-test --policy iox2:$svc --as "$label" --replan 1 --workers 2 --cameras none 2>&1 | tail -3
  kill $spid; wait $spid 2>/dev/null
  touch $out.done
done <<'L'
dg dg 0 1 10000
dg dg 0 2 10000
dg-n100 dg 100 1 10000
dg dg 0 0 20000
dg-star dg-star 0 1 10000
dg-n50 dg 50 1 10000
L
echo "=== $(date -u +%FT%TZ) seed study done"
