#!/usr/bin/env bash
# Sanitizer builds of the suite (docs/reliability.md), called by scripts/test.sh --sanitize | --tsan.
#   address:      build-asan/ (ASan + UBSan, every finding fatal): every suite, the CLI and the CPU and
#                 Vulkan backends included, then every fast test (ctest -LE slow).
#   address --ci: the CI subset (its time budget): the areas of CI_AREAS only (ctest labels = the
#                 tests/ folder names). Left out, and why:
#                   zoo     PyTorch exports of the equivalence zoo run through the CLI: minutes of
#                           Python per run, and the CLI paths it drives are covered by cli/onnx
#                   models  the PyTorch fixture comparison (Python) of the model builder
#                   robot   the embedding API and the installed package (cmake --install plus an app
#                           built against it outside this build's sanitizer flags)
#                   deploy  the deployment suite, the same plans as robot/cli on the host
#                 their folders (and examples/) are not even built in this mode.
#   thread:       build-tsan/ (TSan): the runtime tests that use threads (the CPU worker pool,
#                 several contexts of one engine, two engines on one Vulkan device, the Vulkan
#                 queue), built and run.
# -O1 -g1: cheaper to build than -O2 -g and still line-accurate reports (the CPU kernels keep their
# own -O3). No benchmarks. The Python module is left out (a sanitized extension needs the runtime
# preloaded into python3). Leaks and races inside the Vulkan driver (lavapipe / LLVM, not built with
# sanitizers) are suppressed by library name in tests/sanitizers/*.supp; nothing of vilrt's is.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:?usage: scripts/sanitize.sh address [--ci] | thread}
ci=0
[[ "${2:-}" == "--ci" ]] && ci=1
[[ -n "${2:-}" && $ci == 0 ]] && { echo "scripts/sanitize.sh: unknown option '$2' (--ci)" >&2; exit 2; }
jobs=${VILRT_JOBS:-$(nproc)}
supp=$PWD/tests/sanitizers
CI_AREAS="cli|ir|plan|onnx|compiler|ops|reference|cpu|runtime|vulkan|pipeline|reliability"
CI_SKIP="python;examples;zoo;robot;deploy"
flags="-O1 -g1 -DNDEBUG"
configure() {  # configure DIR SANITIZER SKIP_STAGES
  cmake -S . -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$flags" \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="$flags" -DVILRT_SANITIZE="$2" -DVILRT_BUILD_BENCH=OFF \
    -DVILRT_SKIP_STAGES="$3"
}
t0=$(date +%s)
case "$mode" in
  address)
    dir=build-asan
    if ((ci)); then configure "$dir" address "$CI_SKIP"; else configure "$dir" address python; fi
    cmake --build "$dir" -j"$jobs"
    t1=$(date +%s)
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
    export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$supp/ubsan.supp"
    if ((ci)); then
      ctest --test-dir "$dir" --output-on-failure -j"$jobs" -L "^($CI_AREAS)\$" -LE slow
    else
      ctest --test-dir "$dir" --output-on-failure -j"$jobs" -LE slow
    fi
    ;;
  thread)
    dir=build-tsan
    targets=(test_thread_pool test_runtime_engine test_reliability_concurrency test_cpu_litevilnet test_vulkan_plan)
    configure "$dir" thread python
    cmake --build "$dir" -j"$jobs" --target "${targets[@]}"
    t1=$(date +%s)
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$supp/tsan.supp"
    # the tests that run threads: the pool's stress test, several contexts and engines, LiteViLNet on
    # the pool at every ISA level and thread count, two engines sharing one Vulkan device and queue
    regex='^(test_thread_pool\.|test_reliability_concurrency\.|test_cpu_litevilnet\.'
    regex+='|test_runtime_engine\.Engine\.(TwoContextsInTwoThreadsMatchOneContext|ThreadCountsAndIsaLevelsAgree)'
    regex+='|test_vulkan_plan\.VulkanEngines\.TwoEnginesShareOneDevice)'
    ctest --test-dir "$dir" --output-on-failure -j"$jobs" -R "$regex" -LE slow
    ;;
  *) echo "scripts/sanitize.sh: unknown mode '$mode' (address | thread)" >&2; exit 2 ;;
esac
t2=$(date +%s)
echo "sanitize $mode: build $((t1 - t0)) s, tests $((t2 - t1)) s"
