#!/usr/bin/env bash
# Same-run baseline: vilrt (FP32, FP16-storage, FP16-storage + BF16 dot products) vs ONNX Runtime (onnxruntime-node) vs
# PyTorch eager, on one ONNX export of LiteViLNet, the same inputs and the same thread count, run
# back to back in rounds (so the machine's load hits all of them alike). Prints median latencies,
# ratios, max |output - PyTorch| and road-decision agreement.
#
# usage: bench/compare/run.sh [--threads N] [--shape HxW] [--iterations N] [--warmup N] [--repeats N]
#                             [--rounds N] [--build DIR] [--work DIR] [--no-torch] [--calibrate DIR ...]
# --calibrate DIR (repeatable): also time a bf16 plan calibrated on that folder's real frames
# (`vilrt compile --precision bf16 --calibrate DIR`, compiled once before the rounds) as vilrt_bf16_cal.
# needs: a build (scripts/setup.sh: build/bin/vilrt), Debian's /usr/bin/python3 with
# torch + onnx, node, and `npm install --ignore-scripts` run once in bench/compare.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
threads=2 shape=384x1248 iterations=10 warmup=3 repeats=3 rounds=2 build="$root/build" work="" torch=1 calibrate=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --shape) shape="$2"; shift 2 ;;
    --iterations) iterations="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --repeats) repeats="$2"; shift 2 ;;
    --rounds) rounds="$2"; shift 2 ;;
    --build) build="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --no-torch) torch=0; shift ;;
    --calibrate) calibrate+=(--calibrate "$2"); shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
h="${shape%x*}" w="${shape#*x}"
work="${work:-$build/compare_$shape}"
mkdir -p "$work"
py=/usr/bin/python3
vilrt="$build/bin/vilrt"
[[ -x "$vilrt" ]] || { echo "missing $vilrt (scripts/setup.sh builds it)" >&2; exit 2; }
[[ -d "$here/node_modules/onnxruntime-node" ]] || (cd "$here" && npm install --ignore-scripts --no-audit --no-fund >/dev/null)
if [[ ! -f "$work/model.onnx" ]]; then
  echo "exporting LiteViLNet ${h}x${w} (opset 17, seed 0) and its inputs to $work"
  "$py" "$root/models/python/export_onnx.py" --height "$h" --width "$w" --opset 17 -o "$work/model.onnx" --write-io "$work/io" > "$work/export.log"
fi
: > "$work/results.jsonl"
record() {  # name json-file-or-line
  "$py" -c 'import json,sys; d=json.loads(sys.argv[2]); d["name"]=sys.argv[1]; print(json.dumps(d))' "$1" "$2" >> "$work/results.jsonl"
}
precs=(fp32 fp16 fp16_bf16)
if [[ ${#calibrate[@]} -gt 0 ]]; then
  echo "compiling the calibrated bf16 plan (log: $work/bf16_cal.log)"
  "$vilrt" compile "$work/model.onnx" --backend cpu --precision bf16 "${calibrate[@]}" --threads "$threads" \
    -o "$work/bf16_cal.plan" > "$work/bf16_cal.log" 2>&1
  grep -A2 '^bf16 calibration' "$work/bf16_cal.log" | sed 's/^/  /'
  precs+=(bf16_cal)
fi
for r in $(seq 1 "$rounds"); do
  echo "round $r/$rounds"
  for prec in "${precs[@]}"; do
    flag=""; [[ $prec == fp16 ]] && flag="--fp16"; [[ $prec == fp16_bf16 ]] && flag="--precision bf16"
    model="$work/model.onnx"; [[ $prec == bf16_cal ]] && model="$work/bf16_cal.plan"
    "$vilrt" bench "$model" --backend cpu --threads "$threads" $flag --inputs "$work/io" --warmup "$warmup" \
      --iterations "$iterations" --repeats "$repeats" --no-peak --export-json "$work/vilrt_$prec.json" \
      --save-outputs "$work/out_vilrt_$prec" > "$work/vilrt_$prec.log" 2>&1
    record "vilrt_$prec" "$(cat "$work/vilrt_$prec.json")"
    echo "  vilrt $prec: $(grep -E '^latency' "$work/vilrt_$prec.log")"
  done
  line="$(node "$here/ort_bench.mjs" "$work/model.onnx" "$work/io" "$threads" "$warmup" "$iterations" "$repeats" "$work/out_ort")"
  record ort "$line"
  echo "  ort: $(echo "$line" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["latency_ms"])')"
  if [[ $torch == 1 ]]; then
    line="$("$py" "$here/torch_bench.py" "$work/io" "$threads" 1 "$(( (iterations + 1) / 2 ))" "$repeats" "$work/out_torch")"
    record torch "$line"
    echo "  torch: $(echo "$line" | "$py" -c 'import json,sys; print(json.load(sys.stdin)["latency_ms"])')"
  fi
done
"$py" "$here/compare.py" "$work"
