#!/usr/bin/env bash
# Sanitizer builds of the suite (docs/reliability.md), called by scripts/test.sh --sanitize | --tsan.
#   address: build-asan/ (ASan + UBSan, every finding fatal) — every suite, the CLI and the CPU and
#            Vulkan backends included — then every fast test (ctest -LE slow).
#   thread:  build-tsan/ (TSan) — the runtime tests that use threads (the CPU worker pool, several
#            contexts of one engine, two engines on one Vulkan device, the Vulkan queue) — run.
# The Python module is left out (a sanitized extension needs the runtime preloaded into python3).
# Leaks and races inside the Vulkan driver (lavapipe / LLVM, not built with sanitizers) are
# suppressed by library name in tests/sanitizers/*.supp; nothing of vilrt's is.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:?usage: scripts/sanitize.sh address|thread}
jobs=${VILRT_JOBS:-$(nproc)}
supp=$PWD/tests/sanitizers
t0=$(date +%s)
case "$mode" in
  address)
    dir=build-asan
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVILRT_SANITIZE=address \
      -DVILRT_BUILD_BENCH=OFF -DVILRT_SKIP_STAGES=python
    cmake --build "$dir" -j"$jobs"
    t1=$(date +%s)
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
    export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
    ctest --test-dir "$dir" --output-on-failure -j"$jobs" -LE slow
    ;;
  thread)
    dir=build-tsan
    targets=(test_runtime_engine test_reliability_concurrency test_cpu_litevilnet test_vulkan_plan)
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVILRT_SANITIZE=thread \
      -DVILRT_BUILD_BENCH=OFF -DVILRT_SKIP_STAGES=python
    cmake --build "$dir" -j"$jobs" --target "${targets[@]}"
    t1=$(date +%s)
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
    regex=$(IFS='|'; echo "^(${targets[*]})\\.")
    ctest --test-dir "$dir" --output-on-failure -j"$jobs" -R "$regex" -LE slow
    ;;
  *) echo "scripts/sanitize.sh: unknown mode '$mode' (address | thread)" >&2; exit 2 ;;
esac
t2=$(date +%s)
echo "sanitize $mode: build $((t1 - t0)) s, tests $((t2 - t1)) s"
