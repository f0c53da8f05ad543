#!/bin/bash
# Which part of the paper's warp sets its synthesis yield on this
# simulator's rope and toy (benches/README, "What sets the paper's warp's
# yield here"). The same 50 `dg` states per task (the task's seeds), each
# warped by the paper's method as released and by variants of it:
#   run.sh DEFORMGEN ASSETS OUT
# - released: the `released` preset (flange query, K = N, no decay);
# - released-tcp: the same queried at the tool centre point (the task's
#   `[warping.methods.field] query = "tcp"`), nothing else changed;
# - yawonly-none: the `yawonly` preset (the released warp at the tool
#   centre point, but our IK rule, which refuses a pose it misses) with the
#   task's decay set to none;
# - yawonly-linear: the same with the rope's decay linear (the paper's text);
# - paper: the `paper` preset (the paper's text: tool centre point, the
#   paper's decays, the task's yaw restriction, our IK rule).
# Every run is a resumable `bench generate` folder OUT/runs-<variant>/ and a
# line of OUT/<task>.jsonl; OUT/paired.txt has each variant's successes
# against `released`, state by state.
set -eu
B=$1 ASSETS=$2 OUT=$3
here=$(dirname "$0")
mkdir -p "$OUT"

# A copy of the assets, named $1, whose rope and toy task files are edited
# by the sed script $2 and end with the lines $3.
assets_variant() {
  local copy=$OUT/assets-$1
  rm -rf "$copy" && cp -r "$ASSETS" "$copy"
  for task in rope toy; do
    sed -i "$2" "$copy/tasks/$task.toml"
    printf '%b' "$3" >> "$copy/tasks/$task.toml"
  done
  echo "$copy"
}
tcp=$(assets_variant tcp "" '\n[warping.methods.field]\nquery = "tcp"\n')
none=$(assets_variant none 's/^decay = .*/decay = { kind = "none" }/' "")
linear=$(assets_variant linear 's/^decay = .*/decay = { kind = "linear" }/' "")

run() { # task assets preset variant
  "$B" bench generate --assets "$2" --task "$1" --preset "$3" --states 50 \
    --cameras none --workers 2 --out "$OUT/runs-$4" --json |
    sed "s/^{/{\"variant\":\"$4\",/" >> "$OUT/$1.jsonl"
}
for task in rope toy; do
  rm -f "$OUT/$task.jsonl"
  run "$task" "$ASSETS" released released
  run "$task" "$tcp" released released-tcp
  run "$task" "$none" yawonly yawonly-none
  run "$task" "$ASSETS" paper paper
done
run rope "$linear" yawonly yawonly-linear

pair() { # task variant preset
  python3 "$here/pair.py" "$OUT/runs-released/$1-released" "$OUT/runs-$2/$1-$3"
}
{
  for task in rope toy; do
    pair "$task" released-tcp released
    pair "$task" yawonly-none yawonly
    pair "$task" paper paper
  done
  pair rope yawonly-linear yawonly
} | tee "$OUT/paired.txt"
