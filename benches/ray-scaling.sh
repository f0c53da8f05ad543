#!/usr/bin/env bash
# Wall time of a 16-state rope `generate`: plain, and through the Ray
# launcher on 1, 2 and 4 shards of a local 2-CPU cluster (benches/README.md,
# "Scale-out on Ray"). Run from the repository after
# `cargo build --release --workspace` and installing plugins/policy-python
# with Ray into the Python given as $PYTHON. Writes into $OUT.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
BIN="$ROOT/target/release/deformgen"
PYTHON="${PYTHON:-python3}"
OUT="${OUT:-$ROOT/runs/ray-scaling}"
mkdir -p "$OUT" && cd "$OUT"
rm -rf whole whole.shards s1 s1.shards s2 s2.shards s4 s4.shards times.txt
ARGS=(--task rope --method dg --states 16 --train 10 --test 2 --cameras none --quiet --plugins "$ROOT/target/release")
timed() { local label=$1; shift; local start end; start=$(date +%s.%N); "$@" > "$label.log" 2>&1; end=$(date +%s.%N); echo "$label $(echo "$end - $start" | bc) s" | tee -a times.txt; }
timed whole "$BIN" generate "${ARGS[@]}" --workers 2 --out whole
for k in 1 2 4; do
  cpus=1; [ "$k" = 1 ] && cpus=2
  timed "s$k" "$PYTHON" -m deformgen_policy.ray generate --address local --num-cpus 2 --shards "$k" \
    --cpus-per-task "$cpus" --deformgen "$BIN" -- "${ARGS[@]}" --out "s$k"
done
