#!/bin/bash
# How far apart the warps put the tool on the same states (benches/README,
# "Why DG* is level with DG on the toy"):
#   run.sh DEFORMGEN ASSETS TOY-EXPERIMENT OUT
# The toy: the experiment's own trajectories (DG, DG*, DG*@released,
# DG@released on the training stream's states). The rope: 30 dynamics
# states, warped by the field (DG) and the local rigid fit (DG*) under
# `default` and `released`. Writes OUT/<pair>/trajectory_gap.md, and
# OUT/toy-turn-by-verdict.txt: the toy runs' states by synthesis verdict.
set -eu
B=$1 ASSETS=$2 TOY=$3/data OUT=$4
mkdir -p "$OUT"
gap() {
  "$B" analyze --count 0 --trajectories "$1" --against "$2" --out "$OUT/$3" | head -8
}
gap "$TOY/dg/trajectories" "$TOY/dg-star/trajectories" toy-dg-vs-dg-star
gap "$TOY/dg-released/trajectories" "$TOY/dg-star-released/trajectories" toy-dg-released-vs-dg-star-released
gap "$TOY/dg/trajectories" "$TOY/dg-released/trajectories" toy-dg-vs-dg-released
"$B" analyze --states "$TOY/dg/states" --out "$OUT/toy-states" | head -3

ROPE=$OUT/rope-runs
"$B" perturb --assets "$ASSETS" --task rope --strategy dynamics --count 30 --out "$ROPE/states" | tail -1
for run in "field default dg" "local-rigid default dg-star" \
           "field released dg-released" "local-rigid released dg-star-released"; do
  set -- $run
  "$B" warp --assets "$ASSETS" --task rope --method "$1" --preset "$2" \
    --states "$ROPE/states" --out "$ROPE/$3" | tail -1
done
gap "$ROPE/dg" "$ROPE/dg-star" rope-dg-vs-dg-star
gap "$ROPE/dg-released" "$ROPE/dg-star-released" rope-dg-released-vs-dg-star-released
"$B" analyze --states "$ROPE/states" --out "$OUT/rope-states" | head -3

# The toy's states by synthesis verdict (needs numpy).
runs=()
for run in suite-dg dg dg-star dg-released dg-star-released; do
  "$B" analyze --states "$TOY/$run/states" --out "$OUT/toy-states-$run" > /dev/null
  runs+=("$TOY/$run" "$OUT/toy-states-$run/coverage.json")
done
"${PYTHON:-python3}" "$(dirname "$0")/turn_by_verdict.py" "${runs[@]}" \
  | tee "$OUT/toy-turn-by-verdict.txt"
