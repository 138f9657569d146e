#!/usr/bin/env bash
# Runs the fuzz harness on one reader for a set time on its seeds and prints
# one line of figures.
# Usage: run_fuzzer.sh HARNESS SECONDS WORKDIR READER (SEED... | --folder DIR)
# BISCALE_FUZZ_RUNS=N stops it after N executions if that comes first;
# BISCALE_FUZZ_SEED (default 1, 0: random) seeds the mutations, so that the
# test suite's runs repeat.
# Seeds are files or folders of files; --folder DIR makes one seed per file of
# the folder (its index in name order as the first byte, then its bytes).
# A finding (crash, sanitizer report, leak, an allocation over 1 GiB, an input
# running over 10 s, an exception other than biscale::Error) fails the run and
# leaves the input in WORKDIR/findings.
set -euo pipefail
harness=$1 seconds=$2 work=$3 reader=$4
shift 4
export BISCALE_FUZZ_READER=$reader
unset BISCALE_FUZZ_FOLDER  # set below for a folder format only
rm -rf "$work"
mkdir -p "$work/corpus" "$work/findings" "$work/tmp"
if [[ ${1:-} == --folder ]]; then
  export BISCALE_FUZZ_FOLDER=$2
  i=0
  while IFS= read -r f; do
    { printf "\\x$(printf %02x "$i")"; cat "$f"; } >"$work/corpus/seed-$i"
    i=$((i + 1))
  done < <(find "$2" -maxdepth 1 -type f | LC_ALL=C sort)
else
  for s in "$@"; do
    if [[ -d $s ]]; then find "$s" -maxdepth 1 -type f -exec cp {} "$work/corpus/" \;; else cp "$s" "$work/corpus/"; fi
  done
fi
seeds=$(find "$work/corpus" -type f | wc -l)
status=0
start=$SECONDS
TMPDIR="$work/tmp" ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=0 "$harness" \
  -max_total_time="$seconds" -runs="${BISCALE_FUZZ_RUNS:--1}" -seed="${BISCALE_FUZZ_SEED:-1}" -timeout=10 -malloc_limit_mb=1024 -rss_limit_mb=4096 -print_final_stats=1 \
  -artifact_prefix="$work/findings/" "$work/corpus" >"$work/log" 2>&1 || status=$?
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/log")
peak=$(sed -n 's/^stat::peak_rss_mb: *//p' "$work/log")
elapsed=$((SECONDS - start))
corpus=$(find "$work/corpus" -type f | wc -l)
findings=$(find "$work/findings" -type f | wc -l)
printf '%-14s %10s execs %6s s %6s execs/s %5s seeds %6s corpus %6s MB peak %3s findings\n' \
  "$reader" "${execs:-?}" "$elapsed" "$(( ${execs:-0} / (elapsed > 0 ? elapsed : 1) ))" "$seeds" "$corpus" \
  "${peak:-?}" "$findings"
if ((status != 0 || findings != 0)); then
  tail -n 40 "$work/log"
  exit 1
fi
