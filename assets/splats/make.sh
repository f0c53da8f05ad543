#!/bin/sh
# Makes the bundled splat assets (3DGS PLYs) from the scenes' own geometry:
# the boxes the flat renderer draws, covered with flat Gaussians, a floor and
# walls, and the objects' particles at rest (host/src/render/splat_assets.rs).
# Run from anywhere; it rewrites assets/splats/<task>/ (the robot in <task>/robot/).
set -eu
cd "$(dirname "$0")/../.."
for task in rope toy cloth; do
    cargo run --release --quiet -p deformgen-cli -- make-splats --task "$task" --out assets/splats
done
