#!/usr/bin/env bash
# Incremental recompute benchmark (issue 4, figures 2, 4, 5): on a copy of a SHREC07 store
# (real descriptors), the full recompute, then removing 1 mesh, adding 1 mesh back, and
# relabeling 1 mesh, each as a fraction of the full recompute, with peak memory. Each step is
# timed as the whole commands a user runs (remove / ingest + relabel / relabel, then recompute).
#   tests/bench/bench_incremental.sh BUILD_DIR SHREC_DB OFF_DIR
# SHREC_DB: a database made by `distinct ingest` of OFF_DIR + `distinct classify --cla shrec07.cla`
# (recomputed or not).
# CLA=combined PREFIX=shrec_ run it on the Princeton-size store of make_princeton_size_store.sh
# (its classification "combined" names SHREC07's classes shrec_<class>).
set -euo pipefail
build=$1 src=$2 off=$3
D=$build/cli/distinct
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp "$src" "$work/inc.db"
db=$work/inc.db
# A recomputed store works too: its profiles and runs are dropped from the copy, so that the
# full recompute is one.
# With RECOMPUTE_FLAGS=--approx its FLANN indexes go too (and with them their neighbour lists).
sqlite3 "$db" "pragma foreign_keys = on; delete from profiles; delete from distinction_runs; delete from ann_indexes;"
run() {  # label, command...: prints wall seconds and max RSS
  local label=$1; shift
  /usr/bin/time -f "%e %M" -o "$work/t" "$@" > "$work/out"
  read -r wall rss < "$work/t"
  echo "$label|$wall|$rss|$(tr -d '\n' < "$work/out")"
}
flags=${RECOMPUTE_FLAGS:-}  # e.g. --mmap
cla=${CLA:-shrec07} prefix=${PREFIX:-}
# The meshes the steps touch (SHREC07's by default): MESH is removed and added back into
# MESH_CLASS, RELABEL moves into RELABEL_CLASS.
mesh=${MESH:-400} mesh_class=${MESH_CLASS:-Fourleg} relabel=${RELABEL:-1} relabel_class=${RELABEL_CLASS:-Cup}
full=$(run "full recompute" $D recompute "$db" --classification $cla --json $flags)
rm1=$(run "remove 1 mesh" bash -c "$D remove $db $mesh >/dev/null && $D recompute $db --classification $cla --json $flags")
# Whole commands, as a user runs them: ingest the mesh, put it in its class, recompute.
add1=$(run "add 1 mesh" bash -c "$D ingest $db $off/$mesh.off >/dev/null && $D relabel $db $mesh ${prefix}$mesh_class --classification $cla >/dev/null && $D recompute $db --classification $cla --json $flags")
rel=$(run "relabel 1 mesh" bash -c "$D relabel $db $relabel ${prefix}$relabel_class --classification $cla >/dev/null && $D recompute $db --classification $cla --json $flags")
fresh=$(run "nothing changed" $D recompute "$db" --classification $cla --json $flags)
full_s=$(echo "$full" | cut -d'|' -f2)
printf "%-16s %9s %9s %10s  %s\n" step "wall (s)" "of full" "RSS (MB)" "report"
for r in "$full" "$rm1" "$add1" "$rel" "$fresh"; do
  IFS='|' read -r label wall rss report <<< "$r"
  awk -v l="$label" -v w="$wall" -v f="$full_s" -v r="$rss" -v rep="$report" 'BEGIN { printf "%-16s %9.2f %8.1f%% %10.0f  %s\n", l, w, 100 * w / f, r / 1024, rep }'
done
ls -l "$db" | awk '{printf "database size after: %.0f MB\n", $5/1e6}'
