#!/bin/bash
# Runs an experiment stage by stage, resumable (rerun it after a kill):
#   run_stages.sh DEFORMGEN EXPERIMENT-ARGUMENTS...
# Stages whose names hold "released" run last; then the table is printed.
set -u
B=$1
shift
stages=$($B experiment "$@" --stages | python3 -c '
import sys, json
names = [json.loads(l)["stage"] for l in sys.stdin]
last = [n for n in names if "released" in n]
print("\n".join([n for n in names if n not in last] + last))')
while IFS= read -r s; do
  echo "=== $(date -u +%FT%TZ) $s"
  $B experiment "$@" --only "$s" 2>&1 | grep -v "^\s*$" | tail -3
done <<< "$stages"
echo "=== $(date -u +%FT%TZ) all"
$B experiment "$@" 2>&1 | tail -40
