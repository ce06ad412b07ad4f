#!/usr/bin/env bash
# Runs the whole test suite: setup (packages + build), then every ctest test except those
# labelled 'slow' (run those with: ctest --test-dir build -L slow).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
ctest --test-dir build --output-on-failure -j"$(nproc)" -LE slow
