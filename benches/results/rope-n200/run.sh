#!/bin/bash
# The issue-scale rope experiment, stage by stage (resumable: rerun it).
exec "$(dirname "$0")/../run_stages.sh" /work/runs-bin/deformgen \
  --assets /work/runs-bin/assets --task rope --methods src,dg,smg-star,dg-star,dg@released \
  --train 200 --test 100 --test-others 50 --scale 50,100 --steps 10000 --threads 2 --workers 2 \
  --out /work/runs/rope-table
