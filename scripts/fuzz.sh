#!/usr/bin/env bash
# Runs every file reader's fuzz harness for a set time and prints a table of
# executions, corpus sizes and findings (like a bench target, for longer runs
# than the test suite's). Usage: scripts/fuzz.sh [SECONDS] [HARNESS...]
# Builds build-sanitize/ first (scripts/sanitize.sh's configuration). Work
# folders, corpora and any findings stay in build-sanitize/fuzz-long/NAME.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
bash scripts/sanitize.sh --build-only >/dev/null
names=("$@")
if ((${#names[@]} == 0)); then
  mapfile -t names < <(ctest --test-dir build-sanitize -N -L fuzz | sed -n 's/.*Test *#[0-9]*: fuzz\.//p')
fi
status=0
for name in "${names[@]}"; do
  # The test's own command line, with this run's time and work folder.
  args=$(ctest --test-dir build-sanitize -R "^fuzz\.${name}\$" -V -N | sed -n 's/^.*Test command: //p' | tr -d '"')
  read -r -a argv <<<"$args"
  argv[3]=$seconds
  argv[4]=build-sanitize/fuzz-long/$name
  "${argv[@]}" || status=1
done
exit $status
