#!/bin/bash
# Replan study: the experiment's policies served with --replan 50 (each
# 50-action chunk executed whole before the next plan) where the table's
# rows used --replan 10, evaluated on the experiment's suites as extra
# rows of its table (resumable per row and suite).
set -u
B=/work/runs-bin2/deformgen
A="--assets /work/runs-bin/assets"
X=/work/runs/rope-table
. "$(dirname "$0")/eval_row.sh"
mkdir -p /work/runs/replan-study
# label checkpoint suite
while read -r label checkpoint suite; do
  done_file=/work/runs/replan-study/$label.done
  [ "$suite" != dg-test ] && done_file=/work/runs/replan-study/$label-$suite.done
  if [ -f $done_file ]; then continue; fi
  eval_row "$label" $checkpoint $suite 50
  touch $done_file
done <<'L'
dg-replan50 /work/runs/rope-table/policies/dg dg-test
dg-n100-replan50 /work/runs/rope-table/policies/dg-n100 dg-test
dg-replan50 /work/runs/rope-table/policies/dg smg-test
smg-star-replan50 /work/runs/rope-table/policies/smg-star dg-test
smg-star-replan50 /work/runs/rope-table/policies/smg-star smg-test
dg-star-replan50 /work/runs/rope-table/policies/dg-star dg-test
dg-released-replan50 /work/runs/rope-table/policies/dg-released dg-test
dg-replan50 /work/runs/rope-table/policies/dg hard
dg-seed1-replan50 /work/runs/seed-study/dg-seed1 dg-test
dg-star-seed1-replan50 /work/runs/seed-study/dg-star-seed1 dg-test
dg-n50-replan50 /work/runs/rope-table/policies/dg-n50 dg-test
src-replan50 /work/runs/rope-table/policies/src dg-test
L
echo "=== $(date -u +%FT%TZ) replan study done"
