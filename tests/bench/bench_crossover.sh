#!/usr/bin/env bash
# Exact-with-profiles against approximate-without-profiles by database size (issue 20;
# docs/approximate.md "Approximate distinction"): for each size M, a copy of the store cut to its first M
# meshes (by id; profiles, runs and indexes dropped, then VACUUM), a from-scratch
# `recompute` (exact: profiles stored) and a from-scratch `recompute --approx` (FLANN indexes
# built, no profiles) on their own copies, in one session: wall time, file size before and
# after, and the approximate scores' agreement with the exact ones (per scale: Spearman rank
# correlation and mean absolute difference, the two runs matched by region and scale).
#   tests/bench/bench_crossover.sh BUILD_DIR STORE CLASSIFICATION M [M ...]
# STORE: a database after ingest + classify (recomputed or not); M at most its mesh count.
# ORDER: which M meshes, an SQL expression over meshes.id (default: the first M by id);
# ORDER='(id * 2654435761) % 4294967296' spreads them over a store ingested class by class
# (`distinct generate --database`).
set -euo pipefail
build=$1 src=$2 cla=$3
shift 3
D=$build/cli/distinct
work=$(mktemp -d "${TMPDIR:-/tmp}/bench_crossover.XXXXXX")
trap 'rm -rf "$work"' EXIT
mb() { awk -v b="$(stat -c %s "$1")" 'BEGIN { printf "%.0f", b / 1e6 }'; }
timed() {  # db, options...: wall seconds
  local db=$1 t0 t1
  shift
  t0=$(date +%s.%N)
  "$D" recompute "$db" --classification "$cla" "$@" >/dev/null
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }'
}
printf "%6s | %9s %9s | %9s %9s | %8s | %s\n" meshes "exact s" "exact MB" "approx s" "approx MB" "base MB" \
  "approx vs exact per scale: Spearman / mean abs. difference"
for m in "$@"; do
  cp "$src" "$work/base.db"
  sqlite3 "$work/base.db" "pragma foreign_keys = on;
    delete from profiles; delete from distinction_runs; delete from ann_indexes; delete from target_sets;
    delete from meshes where id not in (select id from meshes order by ${ORDER:-id} limit $m);
    vacuum;"
  cp "$work/base.db" "$work/exact.db"
  cp "$work/base.db" "$work/approx.db"
  te=$(timed "$work/exact.db")
  ta=$(timed "$work/approx.db" --approx)
  agree=$(sqlite3 "$work/exact.db" "attach '$work/approx.db' as a;
    with pairs as materialized (
      select x.scale_index as s, x.value as ex, y.value as ap from distinctions x
      join a.distinctions y on y.region_id = x.region_id and y.scale_index = x.scale_index
      where x.value is not null and y.value is not null),
    ranked as (select s, (rank() over wx + count(*) over wx) / 2.0 as rx, (rank() over wy + count(*) over wy) / 2.0 as ry,
               ex, ap from pairs window wx as (partition by s order by ex), wy as (partition by s order by ap)),
    sums as (select s, count(*) as n, sum(rx) as sx, sum(ry) as sy, sum(rx * rx) as sxx, sum(ry * ry) as syy,
             sum(rx * ry) as sxy, avg(abs(ex - ap)) as mad from ranked group by s)
    select group_concat(printf('%.3f / %.3f', (sxy - sx * sy / n) / sqrt((sxx - sx * sx / n) * (syy - sy * sy / n)), mad), ', ')
    from (select * from sums order by s);")
  printf "%6s | %9s %9s | %9s %9s | %8s | %s\n" "$m" "$te" "$(mb "$work/exact.db")" "$ta" "$(mb "$work/approx.db")" \
    "$(mb "$work/base.db")" "$agree"
  rm -f "$work"/*.db
done
