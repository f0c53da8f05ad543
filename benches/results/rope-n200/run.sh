#!/bin/bash
# The issue-scale rope experiment, stage by stage (resumable: rerun it):
#   run.sh DEFORMGEN ASSETS OUT
# Served checkpoints execute each 50-action chunk whole (the experiment's
# default since "A pause the policy cannot see past"); the fifth run's
# folder (/work/runs/rope-table, at --replan 10) was lost with its machine.
set -u
exec nice -n 5 bash "$(dirname "$0")/../run_stages.sh" "$1" \
  --assets "$2" --task rope --methods src,dg,smg-star,dg-star,dg@released \
  --train 200 --test 100 --test-others 50 --scale 50,100 --steps 10000 --threads 2 --workers 2 \
  --out "$3"
