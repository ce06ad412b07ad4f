#!/usr/bin/env bash
# Single-bit flips past the checksum: compiles LiteViLNet 96x320, writes N mutants (one bit flipped
# in the last 200 KB, checksum re-sealed) and runs `vilrt bench` on each on the CPU. Prints how many
# were refused (a vilrt::Error: exit 2), ran (exit 0), or failed otherwise (a signal, a hang past
# 60 s, a sanitizer report, a non-vilrt exception: exit 3), and keeps those mutants. Not part of the test suite (minutes).
#   tests/plan/bitflip_reseal.sh [BUILD_DIR] [N] [OUT_DIR]
# VILRT=path/to/vilrt runs another build's CLI on the same mutants (e.g. one from before a change).
set -u
BUILD=${1:-build}
N=${2:-1000}
OUT=${3:-$(mktemp -d /tmp/vilrt-bitflip.XXXXXX)}
VILRT=${VILRT:-$BUILD/bin/vilrt}
FLIP=$BUILD/bin/plan_bitflip
mkdir -p "$OUT/crashes"
"$BUILD/bin/vilrt" export-litevilnet --height 96 --width 320 -o "$OUT/g.vgraph" > /dev/null
"$BUILD/bin/vilrt" compile "$OUT/g.vgraph" -o "$OUT/p.plan" > /dev/null
refused=0 ran=0 crashed=0
for seed in $(seq 1 "$N"); do
  "$FLIP" "$OUT/p.plan" "$OUT/m.plan" "$seed" > "$OUT/flip.txt"
  timeout 60 "$VILRT" bench "$OUT/m.plan" --backend cpu --iterations 1 --repeats 1 --warmup 0 --no-peak \
    > "$OUT/log.txt" 2>&1
  rc=$?
  if [ $rc -eq 0 ]; then ran=$((ran + 1))
  elif [ $rc -eq 2 ] && ! grep -q "runtime error\|AddressSanitizer" "$OUT/log.txt"; then refused=$((refused + 1))
  else
    crashed=$((crashed + 1))
    cp "$OUT/m.plan" "$OUT/crashes/crash-$seed.plan"
    echo "seed $seed (byte/bit $(cat "$OUT/flip.txt")): exit $rc: $(tail -n 2 "$OUT/log.txt" | tr '\n' ' ')"
  fi
  [ $((seed % 100)) -eq 0 ] && echo "after $seed: refused $refused, ran $ran, crashed $crashed"
done
echo "mutants $N: refused $refused, ran $ran, crashed $crashed (crashing mutants in $OUT/crashes)"
