#!/usr/bin/env bash
# Same-run Vulkan figures for LiteViLNet at 384x1248 (issue protocol): FP32 and FP16 plans on the
# Vulkan backend with `vilrt bench` (batch 1, FPS mean ± SD over 3 repeats, model only), the CPU
# backend on the same FP32 plan for a ratio, then cold start (empty driver shader cache and empty
# vilrt pipeline cache) and warm start (both caches filled) with bench_vulkan. Rounds alternate the
# configurations so the machine's load hits all of them alike. Runs on lavapipe here and on any GPU
# unchanged (the backend picks the best device: a GPU before a CPU implementation).
#
# usage: bench/vulkan/run.sh [--build DIR] [--shape HxW] [--iterations N] [--rounds N]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
build="$root/build" shape=384x1248 iterations=5 rounds=2
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build="$2"; shift 2 ;;
    --shape) shape="$2"; shift 2 ;;
    --iterations) iterations="$2"; shift 2 ;;
    --rounds) rounds="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
vilrt="$build/bin/vilrt" bv="$build/bin/bench_vulkan"
for b in "$vilrt" "$bv"; do [[ -x "$b" ]] || { echo "missing $b (cmake --build $build)" >&2; exit 2; }; done
h="${shape%x*}" w="${shape#*x}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The driver's shader cache (Mesa's, for lavapipe) is the only thing that survives between processes
# besides vilrt's pipeline cache; point both at scratch folders so "cold" is really cold.
export MESA_SHADER_CACHE_DIR="$work/mesa"
for r in $(seq 1 "$rounds"); do
  echo "== round $r"
  for cfg in "vulkan fp32::--backend vulkan" "vulkan fp16::--backend vulkan --fp16" "cpu fp32::--backend cpu"; do
    name="${cfg%%::*}" args="${cfg#*::}"
    "$vilrt" bench litevilnet --shape "$shape" $args --warmup 2 --iterations "$iterations" --repeats 3 > "$work/out.txt" 2>&1
    [[ $r == 1 && $name == "vulkan fp32" ]] && echo "device: $(sed -n 's/.*\[vulkan: \(.*\)), kernels.*/\1)/p' "$work/out.txt" | head -1)"
    # CPU time per inference is printed too: on a VM whose other tenants steal cycles it moves less than wall time.
    echo "$name: $(grep -E "FPS|median|CPU time" "$work/out.txt" | tr -s ' ' | tr '\n' ' ')"
  done
  rm -rf "$work/mesa" "$work/vkpc"
  for prec in "" "--fp16"; do
    cold=$("$bv" --height "$h" --width "$w" $prec --runs 1 --cache "$work/vkpc" 2>&1 | grep "cold start")
    warm=$("$bv" --height "$h" --width "$w" $prec --runs 1 --cache "$work/vkpc" 2>&1 | grep "cold start")
    echo "start ${prec:-fp32}: empty caches: ${cold#cold start: } | warm caches: ${warm#cold start: }"
  done
done
