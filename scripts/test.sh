#!/usr/bin/env bash
# Runs the whole test suite: setup (packages + build), then every ctest test except those
# labelled 'slow' (run those with: ctest --test-dir build -L slow).
#   scripts/test.sh --target aarch64   the aarch64 lean runtime's suite under qemu-aarch64 (tests/deploy)
#                                      on plans the native build compiles (needs build/ set up)
set -euo pipefail
cd "$(dirname "$0")/.."
# --sanitize: ASan + UBSan build (build-asan/) and the fast tests (--sanitize --ci: the CI subset,
# scripts/sanitize.sh); --tsan: TSan build of the threaded runtime tests (build-tsan/). docs/reliability.md.
case "${1:-}" in --sanitize) VILRT_SETUP_NO_BUILD=1 scripts/setup.sh; exec scripts/sanitize.sh address "${@:2}" ;;
  --tsan) VILRT_SETUP_NO_BUILD=1 scripts/setup.sh; exec scripts/sanitize.sh thread ;; esac
if [[ "${1:-}" == "--target" ]]; then
  [[ "${2:-}" == "aarch64" ]] || { echo "test: --target takes aarch64, got '${2:-}'" >&2; exit 2; }
  [[ -f build/CTestTestfile.cmake ]] || { echo "test: --target aarch64 runs on the plans of the native build/; run scripts/setup.sh (or scripts/test.sh) first" >&2; exit 2; }
  # The host side: plans and the host CPU's outputs in build/testdata/deploy.
  ctest --test-dir build --output-on-failure -j"$(nproc)" -R '^deploy\.'
  scripts/setup.sh --target aarch64
  ctest --test-dir build-aarch64 --output-on-failure -j"$(nproc)" -L deploy
  exit 0
fi
scripts/setup.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" -LE slow
