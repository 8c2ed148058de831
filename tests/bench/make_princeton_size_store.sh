#!/usr/bin/env bash
# A store of the Princeton Shape Benchmark test split's size (907 meshes) from the data we
# have, for the store-path benchmark (docs/measurements.md "The store path against the kernel"): a copy of
# an ingested + classified SHREC07 store (398 meshes) plus the first PSB training meshes by
# name until there are 907, classified as one classification "combined" (SHREC07's classes
# and PSB train.cla's leaf classes, prefixed shrec_ / psb_). Ingest takes ~2 minutes.
#   tests/bench/make_princeton_size_store.sh BUILD_DIR SHREC_DB PSB_DIR OUT_DB
# PSB_DIR holds obj/ and train.cla (../shared/data/unpack.sh puts it at .../psb-train).
# SIZE=907 and SOURCE=shrec07 (the first store's classification) can be changed; the smoke
# run in the suite makes a small one from the built-in database (OFF files in obj/ work too).
set -euo pipefail
build=$1 shrec=$2 psb=$3 out=$4
D=$build/cli/distinct
cp "$shrec" "$out"
have=$($D sql "$out" "SELECT count(*) FROM meshes" -f csv | tail -1)
size=${SIZE:-907} source=${SOURCE:-shrec07}
files=$(ls "$psb"/obj/ | grep -E '[.](obj|off|ply)$' | sort | sed "s|^|$psb/obj/|")
need=$((size - have))
$D ingest "$out" $(echo "$files" | head -n "$need") | tail -1
# Duplicates are skipped by ingest: top up one file at a time until the count is reached.
have=$($D sql "$out" "SELECT count(*) FROM meshes" -f csv | tail -1)
for f in $(echo "$files" | tail -n +"$((need + 1))"); do
  [ "$have" -ge "$size" ] && break
  if $D ingest "$out" "$f" | grep -q " 1 added"; then have=$((have + 1)); fi
done
list=$(mktemp)
trap 'rm -f "$list"' EXIT
$D sql "$out" "SELECT mesh, 'shrec_' || class FROM mesh_classes WHERE classification = '$source'" -f csv | tail -n +2 | tr ',' ' ' > "$list"
# train.cla: "PSB 1", "classes models", then per class "name parent count" and count model ids.
awk 'NR > 2 && NF == 3 && $3 ~ /^[0-9]+$/ && $1 !~ /^[0-9]+$/ { cls = $1; next }
     NR > 2 && NF == 1 && cls != "" { print "m" $1, "psb_" cls }' "$psb/train.cla" >> "$list"
$D classify "$out" --list "$list" --name combined
$D status "$out" | head -3
