# Shared by the study scripts: serve checkpoint $2 with `--replan $4` and
# evaluate it on the experiment's suite $3 as table row $1 (`experiment
# eval --as`), then stop the server. Needs B (the deformgen binary), A
# (its --assets option) and X (the experiment folder).
eval_row() {
  local label=$1 checkpoint=$2 suite=$3 replan=$4
  local svc=deformgen/study/$label-$suite
  $B policy serve $A --checkpoint $checkpoint --service $svc --replan $replan > $X/logs/study-$label-$suite.serve.log 2>&1 &
  local spid=$!
  sleep 5
  echo "=== $(date -u +%FT%TZ) eval $label on $suite"
  $B experiment eval $A --suite $X/suites/$suite --policy iox2:$svc --as "$label" --replan 1 --workers 2 --cameras none 2>&1 | tail -3
  kill $spid; wait $spid 2>/dev/null
}
