#!/bin/bash
# The issue-scale rope experiment, stage by stage (resumable: rerun it).
set -u
B=/work/runs-bin/deformgen
ARGS="--assets /work/runs-bin/assets --task rope --methods src,dg,smg-star,dg-star,dg@released --train 200 --test 100 --test-others 50 --scale 50,100 --steps 10000 --threads 2 --workers 2 --out /work/runs/rope-table"
stages=$($B experiment $ARGS --stages | python3 -c '
import sys, json
names = [json.loads(l)["stage"] for l in sys.stdin]
last = [n for n in names if "released" in n]
print("\n".join([n for n in names if n not in last] + last))')
while IFS= read -r s; do
  echo "=== $(date -u +%FT%TZ) $s"
  $B experiment $ARGS --only "$s" 2>&1 | grep -v "^\s*$" | tail -3
done <<< "$stages"
echo "=== $(date -u +%FT%TZ) all"
$B experiment $ARGS 2>&1 | tail -40
