#!/bin/bash
# The toy experiment at the scale (N = 200; 100 DG test states, 50 in
# the others), stage by stage; resumable: rerun it after a kill.
#   run.sh DEFORMGEN ASSETS OUT
# (these sessions: /work/runs-bin8/deformgen /work/runs-bin8/assets /work/runs/toy-n200)
set -u
here=$(dirname "$0")
nice -n 5 bash "$here/../run_stages.sh" "$1" --assets "$2" \
  --task toy --methods src,dg,smg-star,dg-star,dg@released --train 200 --test 100 \
  --test-others 50 --steps 10000 --threads 2 --workers 2 --out "$3"
