#!/usr/bin/env bash
# Quick start (2): set up, build, and run the whole test suite: the Release
# build's tests (labels unit, heavy, accuracy, cli), then the second
# configuration, scripts/sanitize.sh (the unit tests and every file reader's
# fuzz harness under AddressSanitizer and UndefinedBehaviorSanitizer).
# Usage: scripts/test.sh [--fast]   (--fast: the Release build's `unit` tests only)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
if [[ ${1:-} == --fast ]]; then
  ctest --test-dir build --output-on-failure -j "$(nproc)" -L unit
  exit 0
fi
ctest --test-dir build --output-on-failure -j "$(nproc)"
bash scripts/sanitize.sh
