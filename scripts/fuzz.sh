#!/usr/bin/env bash
# Runs every file reader's fuzz harness for longer than the test suite does
# and prints a table of executions, rates, corpus sizes and findings (like a
# bench target). Usage:
#   scripts/fuzz.sh [--runs N] [--jobs J] [SECONDS] [HARNESS...]
# Each harness runs until SECONDS (default 600) or N executions, whichever
# comes first, J harnesses at a time (default 1), each from a random seed
# (the test suite's runs use a fixed one). Builds build-sanitize/ first
# (scripts/sanitize.sh's configuration). Work folders, corpora and any
# findings stay in build-sanitize/fuzz-long/NAME.
set -euo pipefail
cd "$(dirname "$0")/.."
runs=-1 jobs=1
while [[ ${1:-} == --* ]]; do
  case $1 in
    --runs) runs=$2 ;;
    --jobs) jobs=$2 ;;
    *) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift 2
done
seconds=${1:-600}
shift || true
bash scripts/sanitize.sh --build-only >/dev/null
names=("$@")
if ((${#names[@]} == 0)); then
  mapfile -t names < <(ctest --test-dir build-sanitize -N -L fuzz | sed -n 's/.*Test *#[0-9]*: fuzz\.//p')
fi
mkdir -p build-sanitize/fuzz-long
run_one() {
  local name=$1 args argv
  # The test's own command line, with this run's time and work folder.
  args=$(ctest --test-dir build-sanitize -R "^fuzz\.${name}\$" -V -N | sed -n 's/^.*Test command: //p' | tr -d '"')
  read -r -a argv <<<"$args"
  argv[3]=$seconds
  argv[4]=build-sanitize/fuzz-long/$name
  BISCALE_FUZZ_RUNS=$runs BISCALE_FUZZ_SEED=0 "${argv[@]}" >"build-sanitize/fuzz-long/$name.out" 2>&1
}
status=0
running=0
for name in "${names[@]}"; do
  if ((running == jobs)); then
    wait -n || status=1
    running=$((running - 1))
  fi
  run_one "$name" &
  running=$((running + 1))
done
while ((running > 0)); do
  wait -n || status=1
  running=$((running - 1))
done
for name in "${names[@]}"; do cat "build-sanitize/fuzz-long/$name.out"; done
exit $status
