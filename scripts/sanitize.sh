#!/usr/bin/env bash
# The second test configuration: biscale built by clang with AddressSanitizer
# and UndefinedBehaviorSanitizer (any report fails) and its debug checks on
# (BISCALE_DCHECK; no NDEBUG, Eigen's own assertions left off for speed) into
# build-sanitize/, running the fast tests (label `unit`; the `heavy` ones,
# which take seconds each even in Release, are left out) and every file
# reader's fuzz harness for BISCALE_FUZZ_SECONDS (label `fuzz`).
# Usage: scripts/sanitize.sh [--build-only]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
seconds=${BISCALE_FUZZ_SECONDS:-30}
source scripts/compiler-cache.sh
cmake -S . -B build-sanitize -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DEIGEN_NO_DEBUG" -DBISCALE_SANITIZE=ON -DBISCALE_FUZZ=ON \
  -DBISCALE_BUILD_BENCH=OFF -DBISCALE_FUZZ_SECONDS="$seconds" "${launcher[@]}"
cmake --build build-sanitize -j "$(nproc)"
[[ ${1:-} == --build-only ]] && exit 0
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1
export LSAN_OPTIONS=suppressions=$PWD/tests/sanitizer/lsan.supp:print_suppressions=0
ctest --test-dir build-sanitize --output-on-failure -j "$(nproc)" -L 'unit|fuzz'
