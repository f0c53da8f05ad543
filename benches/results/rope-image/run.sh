#!/bin/bash
# The rope's image rows at the scale (1 Src and DG), stage by stage;
# resumable: rerun it after a kill.
#   run.sh DEFORMGEN ASSETS OUT
# (this session: /work/runs-bin6/deformgen /work/runs-bin6/assets /work/runs/rope-image)
set -u
here=$(dirname "$0")
nice -n 5 bash "$here/../run_stages.sh" "$1" --assets "$2" \
  --task rope --methods src,dg --train 200 --test 100 --test-others 50 --policy image \
  --steps 5000 --batch 32 --threads 2 --workers 2 --out "$3"
