#!/bin/bash
# The keypoints policy on the image run's own 200 DG demonstrations, served
# and evaluated on the same 100 dg-test states without cameras (as run on
# 2026-12-20; paths of that machine).
set -u
B=/work/runs-bin8/deformgen
S=deformgen/rope-image/dg-keypoints
cd /work/runs
$B train --dataset rope-image/data/dg/train/lerobot-v3 --policy keypoints --steps 10000 --batch 64 \
  --seed 0 --threads 2 --quiet --out rope-image-kp/dg-bin8
$B policy serve --checkpoint rope-image-kp/dg-bin8 --service $S --replan 50 > rope-image-kp/serve.log 2>&1 &
SP=$!
sleep 3
$B --assets /work/runs-bin6/assets eval --task rope --states rope-image/suites/dg-test --policy iox2:$S \
  --protocol released --replan 1 --workers 2 --cameras none --out rope-image-kp/dg-test 2>&1 | tail -1
kill $SP
