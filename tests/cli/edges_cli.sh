#!/usr/bin/env bash
# Regression tests of the command line for issue 38 (numbered as there). Usage:
#   edges_cli.sh CASE DISTINCT SCRATCH
# Each case exits 0 when the behaviour is right and prints what was wrong otherwise.
source "$(dirname "$0")/cli_cases.sh"
small_db() {  # small_db NAME: 12 meshes in 4 classes, 8 points, recomputed
  "$distinct" generate --database gen --per-class 3 --seed 2 > /dev/null || exit 1
  grep -E '^(mug|cup|chair|hammer)_' gen/classes.txt > classes.txt
  mkdir -p meshes && for m in $(awk '{print $1}' classes.txt); do cp "gen/meshes/$m.off" meshes/; done
  "$distinct" init "$1" > /dev/null || exit 1
  "$distinct" ingest "$1" meshes -n 8 > /dev/null || exit 1
  "$distinct" classify "$1" --list classes.txt --name demo > /dev/null || exit 1
  "$distinct" recompute "$1" > /dev/null || exit 1
}

case "$case_name" in
  missing_table)  # item 6: a profiles table dropped by hand while the run is fresh
    small_db s.db
    sqlite3 s.db "DROP TABLE profiles" || exit 1
    expect 1 "$distinct" status s.db
    need_in out.txt "missing table profiles"
    need_in err.txt "run \`distinct recompute s.db\`"
    expect 0 "$distinct" recompute s.db
    need_in out.txt "made again: table profiles"
    need_in out.txt "12 meshes: 528 profile pairs computed, 0 reused"
    expect 0 "$distinct" status s.db
    need_in out.txt "file: sound"
    expect 0 "$distinct" eval s.db --k 1 --methods distinction
    expect 0 "$distinct" recompute s.db
    need_in out.txt "distinctions already fresh"
    # Emptied rather than dropped: the same.
    sqlite3 s.db "DELETE FROM profiles" || exit 1
    expect 0 "$distinct" recompute s.db
    need_in out.txt "528 profile pairs computed"
    ;;
  status_deep)  # item 13: a descriptor blob shortened: status --deep sees what quick_check cannot
    small_db s.db
    sqlite3 s.db "UPDATE descriptors SET value = substr(value, 1, 100) WHERE region_id = (SELECT min(region_id) FROM descriptors) AND scale_index = 0" || exit 1
    expect 0 "$distinct" status s.db
    expect 1 "$distinct" status s.db --deep
    need_in out.txt "1 descriptors: blobs of the wrong size"
    need_in out.txt "every blob's size"
    sqlite3 s.db "UPDATE meshes SET vertices = substr(vertices, 1, 24) WHERE name = 'cup_00'" || exit 1
    expect 1 "$distinct" status s.db --deep
    need_in out.txt "meshes: geometry blobs of the wrong size (first: mesh cup_00)"
    ;;
  allow_stale)  # item 13: render, export, gallery, icon(s), simplify read a stale run when asked
    small_db s.db
    expect 0 "$distinct" relabel s.db mug_00 cup
    expect 1 "$distinct" render s.db mug_01 --out r.png
    need_in err.txt "allow stale"
    expect 0 "$distinct" render s.db mug_01 --out r.png --allow-stale --size 64
    need_in err.txt "drawn from a stale run"
    expect 1 "$distinct" export s.db mug_01 --out e.ply
    expect 0 "$distinct" export s.db mug_01 --out e.ply --allow-stale
    need_in err.txt "drawn from a stale run"
    expect 0 "$distinct" icon s.db mug_01 --out i.png --allow-stale --size 32
    expect 0 "$distinct" simplify s.db mug_01 --faces 50 --out x.ply --allow-stale
    expect 1 "$distinct" gallery s.db --out g --size 64 --icon-size 32 --no-viewer
    expect 0 "$distinct" gallery s.db --out g --size 64 --icon-size 32 --allow-stale
    need_in out.txt "12 meshes"
    need_in err.txt "drawn from a stale run"
    ;;
  simplify_target)  # item 7: never below the target, and say what was reached
    small_db s.db
    expect 0 "$distinct" simplify s.db mug_01 --faces 1 --out one.ply
    need_in out.txt "not the 1 asked for"
    "$distinct" describe one.ply -n 1 -s 1 > /dev/null 2> err.txt || fail "the 1-face result is not a mesh: $(cat err.txt)"
    expect 0 "$distinct" simplify s.db mug_01 --faces 20 --out twenty.ply
    need_in out.txt "-> 20 triangles"
    ;;
  relabel_only)  # item 12: relabel without --classification takes the only one
    small_db s.db
    expect 0 "$distinct" relabel s.db mug_00 cup
    need_in out.txt "mug_00 is now in class cup"
    expect 0 "$distinct" status s.db
    need_in out.txt "demo (version 2"
    ;;
  *) echo "unknown case $case_name"; exit 2 ;;
esac
finish
