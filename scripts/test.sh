#!/usr/bin/env bash
# Quick start (2): set up, build, and run the whole test suite of the Release
# build (labels unit, heavy, accuracy, cli). The second configuration,
# scripts/sanitize.sh (the unit tests and every reader's fuzz harness under
# AddressSanitizer and UndefinedBehaviorSanitizer), runs apart until its
# last findings are fixed (README, "Tests").
# Usage: scripts/test.sh [--fast]   (--fast: the Release build's `unit` tests only)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
if [[ ${1:-} == --fast ]]; then
  ctest --test-dir build --output-on-failure -j "$(nproc)" -L unit
  exit 0
fi
ctest --test-dir build --output-on-failure -j "$(nproc)"
