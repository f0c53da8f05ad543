#!/bin/bash
# LeRobot's ACT beside our keypoints policy on the rope's DG data at N = 200
# (docs/lerobot.md), resumable (rerun it after a kill):
#   run.sh DEFORMGEN ASSETS OUT LEROBOT_PYTHON
# 1. The experiment with DG alone: its data, its suites, our policy's row.
# 2. ACT trained by lerobot-train on the same data (CPU-sized: dim 128,
#    2 encoder layers, chunk 50; 5,000 steps of 32 at lr 1e-4).
# 3. ACT served by deformgen_policy.lerobot_policy and evaluated on every
#    suite with states as the table's row lerobot-act.
set -u
B=$1 ASSETS=$2 X=$3 PY=$4
here=$(cd "$(dirname "$0")" && pwd)
nice -n 5 bash "$here/../run_stages.sh" "$B" --assets "$ASSETS" --task rope --methods dg \
  --train 200 --test 100 --test-others 50 --steps 10000 --threads 2 --workers 2 \
  --out "$X" || exit 1

act=$X/lerobot-act
mkdir -p "$X/logs"
if [ ! -f "$act.done" ]; then
  resume=()
  if [ -f "$act/checkpoints/last/pretrained_model/train_config.json" ]; then
    resume=(--resume=true "--config_path=$act/checkpoints/last/pretrained_model/train_config.json")
  fi
  echo "=== $(date -u +%FT%TZ) lerobot-train act ${resume[*]}"
  HF_HUB_OFFLINE=1 nice -n 5 "$PY" -m lerobot.scripts.lerobot_train \
    --dataset.repo_id=deformgen/rope "--dataset.root=$X/data/dg/train/lerobot-v3" \
    --dataset.video_backend=pyav \
    --policy.type=act --policy.device=cpu --policy.push_to_hub=false \
    --policy.pretrained_backbone_weights=null \
    --policy.dim_model=128 --policy.n_heads=8 --policy.dim_feedforward=512 \
    --policy.n_encoder_layers=2 --policy.n_decoder_layers=1 --policy.n_vae_encoder_layers=2 \
    --policy.chunk_size=50 --policy.n_action_steps=50 --policy.optimizer_lr=1e-4 \
    --batch_size=32 --steps=5000 --save_freq=1000 --log_freq=500 --num_workers=1 \
    --seed=0 --wandb.enable=false "--output_dir=$act" "${resume[@]}" \
    >> "$X/logs/lerobot-train.log" 2>&1 || { echo "lerobot-train failed: see $X/logs/lerobot-train.log"; exit 1; }
  touch "$act.done"
fi

for suite in dg-test smg-test hard; do
  marker=$X/evals/lerobot-act-$suite.done
  [ -f "$marker" ] && continue
  states=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['states'])" "$X/suites/$suite/suite.json")
  [ "$states" -gt 0 ] || continue
  svc=deformgen/lerobot/act-$suite
  log=$X/logs/lerobot-act-$suite.serve.log
  "$PY" -m deformgen_policy.lerobot_policy "$act/checkpoints/last/pretrained_model" --service "$svc" > "$log" 2>&1 &
  spid=$!
  until grep -q '^serving' "$log"; do
    kill -0 $spid 2>/dev/null || { echo "the wrapper stopped: see $log"; exit 1; }
    sleep 0.5
  done
  echo "=== $(date -u +%FT%TZ) eval lerobot-act on $suite"
  nice -n 5 "$B" experiment eval --assets "$ASSETS" --suite "$X/suites/$suite" --policy "iox2:$svc" \
    --as lerobot-act --replan 50 --cameras none --workers 2 2>&1 | tail -3
  evaluated=${PIPESTATUS[0]}
  kill $spid; wait $spid 2>/dev/null
  [ "$evaluated" -eq 0 ] || exit 1
  touch "$marker"
done
"$B" experiment --assets "$ASSETS" --task rope --methods dg --train 200 --test 100 --test-others 50 \
  --steps 10000 --threads 2 --workers 2 --out "$X" --table | tail -30
