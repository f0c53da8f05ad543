#!/bin/bash
# DG's image checkpoint on dg-test with its images through the datasets' codec (`eval --images video`; as run on 2026-12-20, paths of that machine).
set -u
B=/work/runs-bin8/deformgen
S=deformgen/rope-image/dg-video
OUT=/work/runs/rope-image-video
mkdir -p $OUT
$B policy serve --checkpoint /work/runs/rope-image/policies/dg --service $S --replan 50 > $OUT/serve.log 2>&1 &
SP=$!
sleep 5
for images in video; do
  nice -n 5 $B --assets /work/runs-bin6/assets eval --task rope --states /work/runs/rope-image/suites/dg-test \
    --policy iox2:$S --protocol released --replan 1 --workers 2 --size 96x56 --images $images \
    --out $OUT/dg-test-$images 2>&1 | tail -3
done
kill $SP
