#!/usr/bin/env bash
# A gallery of 402 meshes (the built-in database's six classes, 67 meshes each, 16 region
# points per mesh so that it builds in about a minute), for the viewer's timing check: the
# gallery page and the viewer must open in under 3 s at this size (viewer_check.py).
#   gallery_400.sh DISTINCT WORK_DIR
set -euo pipefail
D=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
"$D" generate --database "$work/meshes" --per-class 67 --seed 4 > /dev/null
"$D" init "$work/g.db" > /dev/null
"$D" ingest "$work/g.db" "$work/meshes/meshes" --points 16 | tail -1
"$D" classify "$work/g.db" --list "$work/meshes/classes.txt" --name demo
"$D" recompute "$work/g.db" | tail -1
"$D" gallery "$work/g.db" --out "$work/gallery"
