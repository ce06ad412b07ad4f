#!/usr/bin/env bash
# The main job: set up and build, create LiteViLNet at the paper's 384x1248, and describe it.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
OUT=${VILRT_DEMO_OUT:-out/demo}
mkdir -p "$OUT"
V=build/bin/vilrt
$V export-litevilnet --height 384 --width 1248 -o "$OUT/litevilnet.vgraph"
$V inspect "$OUT/litevilnet.vgraph"
