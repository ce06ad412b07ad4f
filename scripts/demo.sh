#!/usr/bin/env bash
# The main job: set up and build; create LiteViLNet at the paper's 384x1248; compile it into a plan;
# benchmark it with the paper's model-only protocol (batch 1, FPS mean ± SD over 3 repeats); segment
# a real KITTI frame (RGB + Velodyne scan -> ADI) into a drivable-area mask, heatmap, overlay and path.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT=${VILRT_DEMO_OUT:-out/demo}
DATA=${VILRT_DATA_DIR:-../shared/data}
mkdir -p "$OUT"
V=build/bin/vilrt
$V export-litevilnet --height 384 --width 1248 -o "$OUT/litevilnet.vgraph"
$V inspect "$OUT/litevilnet.vgraph"
$V compile "$OUT/litevilnet.vgraph" -o "$OUT/litevilnet.plan"
$V bench "$OUT/litevilnet.plan" --backend cpu --warmup 5 --iterations 10 --repeats 3
$V segment --plan "$OUT/litevilnet.plan" \
  --rgb "$DATA/kitti_object/image_2/000001.png" \
  --lidar "$DATA/kitti_object/velodyne/000001.bin" \
  --calib "$DATA/kitti_object/calib/000001.txt" -o "$OUT/segment_000001"
echo "demo: outputs in $OUT/ (the weights are seeded, not trained: the mask shows the pipeline, not a prediction)"
