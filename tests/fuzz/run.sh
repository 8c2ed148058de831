#!/usr/bin/env bash
# Runs every libFuzzer target of a -DDISTINCT_FUZZ=ON build (tests/fuzz/README.md):
#   tests/fuzz/run.sh BUILD_DIR SECONDS_PER_TARGET [WORK_DIR]
# Each target first replays its saved crash inputs (tests/fuzz/crashes/NAME: each must now
# pass), then fuzzes for the given time from a copy of tests/fuzz/corpus/NAME in WORK_DIR
# (default: a temporary directory; the repository's corpus is not changed). New crash
# inputs land in WORK_DIR/crashes/NAME; the script fails if there are any. One line per
# target: executions, coverage, corpus size.
set -uo pipefail
build=$(realpath "$1")
secs=$2
here=$(cd "$(dirname "$0")" && pwd)
work=${3:-$(mktemp -d)}
mkdir -p "$work/tmp"
status=0
for t in ${TARGETS:-mesh_off mesh_ply mesh_obj mesh_any cla class_list database store_blobs sql_functions ann_index}; do
  exe=$build/tests/fuzz/fuzz_$t
  [ -x "$exe" ] || { echo "$t: $exe not built"; status=1; continue; }
  mkdir -p "$work/$t" "$work/crashes/$t"
  cp -n "$here/corpus/$t"/* "$work/$t/" 2>/dev/null
  if [ -d "$here/crashes/$t" ]; then
    TMPDIR=$work/tmp "$exe" -runs=0 "$here/crashes/$t"/* > "$work/replay_$t.txt" 2>&1 ||
      { echo "$t: a saved crash input fails again:"; tail -20 "$work/replay_$t.txt"; status=1; }
  fi
  TMPDIR=$work/tmp "$exe" "$work/$t" -max_total_time="$secs" -rss_limit_mb=2048 -timeout=20 \
    -artifact_prefix="$work/crashes/$t/" -print_final_stats=1 > "$work/log_$t.txt" 2>&1
  rc=$?
  execs=$(grep -o 'number_of_executed_units: [0-9]*' "$work/log_$t.txt" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$work/log_$t.txt" | tail -1 | grep -o '[0-9]*$')
  echo "$t: ${execs:-?} executions in ${secs} s, coverage ${cov:-?} edges, corpus $(ls "$work/$t" | wc -l) inputs, exit $rc"
  if [ $rc -ne 0 ] || [ -n "$(ls -A "$work/crashes/$t")" ]; then
    echo "$t: CRASH, inputs in $work/crashes/$t:"; grep -A3 -E "ERROR|runtime error|SUMMARY" "$work/log_$t.txt" | head -20
    status=1
  fi
done
exit $status
