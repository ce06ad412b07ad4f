#!/usr/bin/env bash
# bench/python/run.sh [BUILD=build] — Python call overhead of Context.run() over C++ run(), on the
# built-in LiteViLNet at 96 x 320 (the figure of docs/python.md) and on a 4-op elementwise plan (where
# the model time is near zero, so the difference is the call overhead alone).
set -euo pipefail
cd "$(dirname "$0")/../.."
B=${1:-build}
W=$B/bench-python
mkdir -p "$W"
cmake --build "$B" --target vilrt vilrt_python bench_python_run_cpp >/dev/null
"$B/bin/vilrt" export-litevilnet --height 96 --width 320 --no-aux -o "$W/lv96x320.vgraph" >/dev/null
export PYTHONPATH=$B/python
/usr/bin/python3 - "$W" <<'PY'
import sys, pathlib, vilrt
sys.path.insert(0, "python/tests")
from conftest import _tiny_onnx
w = pathlib.Path(sys.argv[1])
vilrt.compile(w / "lv96x320.vgraph", w / "lv96x320.plan")
_tiny_onnx(w / "tiny.onnx")
vilrt.compile(w / "tiny.onnx", w / "tiny.plan")
PY
for p in "$W/lv96x320.plan" "$W/tiny.plan"; do
  /usr/bin/python3 bench/python/bench_overhead.py "$p" --cpp "$B/bin/bench_python_run_cpp" --iterations "${ITERATIONS:-1000}"
done
