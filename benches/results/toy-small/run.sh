#!/bin/bash
# The toy experiment at a quarter of the issue's scale, stage by stage (resumable: rerun it).
# The two released methods were added at the end of --methods to a run of the first four.
exec "$(dirname "$0")/../run_stages.sh" target/release/deformgen \
  --assets assets --task toy --methods src,dg,smg-star,dg-star,dg-star@released,dg@released \
  --train 50 --test 30 --test-others 20 --steps 10000 --threads 2 --workers 2 \
  --out runs/toy-small
