# Shared by the study scripts (B: the deformgen binary, A: its --assets
# option, X: the experiment folder).

# Serves checkpoint $2 with `--replan $4` and evaluates it on the
# experiment's suite $3 as table row $1 (`experiment eval --as`), then
# stops the server. The evaluation starts once the server says it listens;
# the function fails as the evaluation does.
eval_row() {
  local label=$1 checkpoint=$2 suite=$3 replan=$4
  local svc=deformgen/study/$label-$suite
  local log=$X/logs/study-$label-$suite.serve.log
  $B policy serve $A --checkpoint $checkpoint --service $svc --replan $replan > $log 2>&1 &
  local spid=$!
  until grep -q '^serving' $log; do
    kill -0 $spid 2>/dev/null || { echo "policy serve for $label stopped: see $log"; return 1; }
    sleep 0.2
  done
  echo "=== $(date -u +%FT%TZ) eval $label on $suite"
  $B experiment eval $A --suite $X/suites/$suite --policy iox2:$svc --as "$label" --replan 1 --workers 2 --cameras none 2>&1 | tail -3
  local evaluated=${PIPESTATUS[0]}
  kill $spid
  wait $spid 2>/dev/null
  return $evaluated
}

# Trains the keypoints policy $2 (`train`'s own options after $3: the
# dataset, steps, seed, episodes) and evaluates it on dg-test as row $1 at
# `--replan $3`, once: a checkpoint with a .done marker is skipped.
study_row() {
  local label=$1 out=$2 replan=$3
  shift 3
  if [ -f $out.done ]; then return 0; fi
  mkdir -p "$(dirname $out)"
  echo "=== $(date -u +%FT%TZ) train $label"
  $B train $A "$@" --policy keypoints --batch 64 --threads 2 --quiet --out $out || exit 1
  eval_row "$label" $out dg-test $replan || exit 1
  touch $out.done
}
