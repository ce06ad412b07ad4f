#!/usr/bin/env bash
# Runs the whole test suite: setup (packages + build), then every ctest test except those
# labelled 'slow' (run those with: ctest --test-dir build -L slow).
set -euo pipefail
cd "$(dirname "$0")/.."
# --sanitize: ASan + UBSan build (build-asan/) and the fast tests; --tsan: TSan build of the
# threaded runtime tests (build-tsan/). docs/reliability.md.
case "${1:-}" in --sanitize) VILRT_SETUP_NO_BUILD=1 scripts/setup.sh; exec scripts/sanitize.sh address ;;
  --tsan) VILRT_SETUP_NO_BUILD=1 scripts/setup.sh; exec scripts/sanitize.sh thread ;; esac
scripts/setup.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" -LE slow
