#!/usr/bin/env bash
# Approximate distinction against exact (issue 4): on copies of a SHREC07 store, the exact full
# recompute (the baseline, same run), then `recompute --approx` with a few neighbour / check
# budgets, each with its time and its error against the exact scores (per scale: mean absolute
# difference and Spearman rank correlation, sql/analysis/compare_runs.sql). All runs stand
# side by side in one database; each comparison is against the newest approx run. The first
# approx run builds the FLANN indexes; the later ones load them from the database.
#   tests/bench/bench_approx.sh BUILD_DIR SHREC_DB CLASSIFICATION
# SHREC_DB: a database made by `distinct ingest` + `distinct classify` (no recompute yet).
set -euo pipefail
build=$1 src=$2 cla=$3
D=$build/cli/distinct
here=$(cd "$(dirname "$0")/../.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$src" "$work/runs.db"
run() {  # label, db, options...: prints the wall time, peak RSS and the JSON report
  local label=$1 db=$2; shift 2
  /usr/bin/time -f "%e %M" -o "$work/t" "$D" recompute "$db" --classification "$cla" --json "$@" > "$work/out"
  read -r wall rss < "$work/t"
  echo "$label: ${wall} s, peak RSS $((rss / 1024)) MB: $(cat "$work/out")"
  echo "$wall" > "$work/last"
}
run "exact, full recompute (baseline)" "$work/runs.db"
exact=$(cat "$work/last")
for cfg in "256 1024" "128 512" "64 256" "256 1024"; do
  set -- $cfg
  run "approx, $1 neighbours, $2 checks" "$work/runs.db" --approx --neighbors "$1" --checks "$2"
  awk -v a="$(cat "$work/last")" -v e="$exact" 'BEGIN { printf "  speed-up over exact: %.2fx\n", e / a }'
  sqlite3 -header -column "$work/runs.db" ".param set :cla $cla" ".read $here/sql/analysis/compare_runs.sql" | sed 's/^/  /'
done
