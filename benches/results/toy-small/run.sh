#!/bin/bash
# The toy experiment, stage by stage (resumable: rerun it).
set -u
B=target/release/deformgen
ARGS="--assets assets --task toy --methods src,dg,smg-star,dg-star --train 50 --test 30 --test-others 20 --steps 10000 --threads 2 --workers 2 --out runs/toy-small"
stages=$($B experiment $ARGS --stages | python3 -c '
import sys, json
print("\n".join(json.loads(l)["stage"] for l in sys.stdin))')
while IFS= read -r s; do
  echo "=== $(date -u +%FT%TZ) $s"
  $B experiment $ARGS --only "$s" 2>&1 | grep -v "^\s*$" | tail -3
done <<< "$stages"
echo "=== $(date -u +%FT%TZ) all"
$B experiment $ARGS 2>&1 | tail -40
