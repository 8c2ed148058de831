#!/usr/bin/env bash
# The growth curve (docs/scale.md "Growth"): stores of growing size, each made from the one
# before by ingesting the next meshes of ORDER (research/perturbed_copies.py's order.txt:
# "FILE CLASS" per line), and on a copy of each the recompute modes from scratch; per row the
# wall time, peak memory (max RSS, /usr/bin/time) and the file size before and after.
#   tests/bench/bench_growth.sh BUILD_DIR ORDER OUT_DIR SIZE...
# MODES (default "with without approx"): with = exact storing profiles (--profile-budget
# unlimited), without = exact keeping none (--profile-budget 0), approx = --approx (FLANN),
# ivfpq = --approx --index ivfpq (faiss).
# INGEST_FLAGS (default "-s 1": one scale of the four, see docs/scale.md) and RECOMPUTE_FLAGS
# are passed on. WITH_MAX (default 2000): the largest size at which `with` runs (its file
# grows as m^2). Prints one line per (size, mode) as it goes, then the table (also written to
# OUT_DIR/table.md, which build/tests/plot_growth draws).
set -euo pipefail
build=$1 order=$2 out=$3
shift 3
D=$build/cli/distinct
modes=${MODES:-with without approx}
ingest_flags=${INGEST_FLAGS:--s 1}
with_max=${WITH_MAX:-2000}
mkdir -p "$out"
store=$out/store.db
rm -f "$store" "$store"-wal "$store"-shm
"$D" init "$store" >/dev/null
have=0
rows=()
measure() {  # NAME DB CMD...: "seconds peak_MB" of the command
  local name=$1
  shift
  /usr/bin/time -f "%e %M" -o "$out/time.txt" "$@" >"$out/$name.log" 2>&1 || { cat "$out/$name.log" >&2; exit 1; }
  awk '{printf "%.1f %.0f", $1, $2 / 1024}' "$out/time.txt"
}
mb() { du -m --apparent-size "$1" | cut -f1; }
for size in "$@"; do
  if [ "$size" -gt "$have" ]; then
    sed -n "$((have + 1)),${size}p" "$order" | cut -d' ' -f1 >"$out/next.txt"
    t=$(measure ingest_$size "$D" ingest "$store" $(cat "$out/next.txt") $ingest_flags)
    head -n "$size" "$order" | awk '{n = $1; sub(".*/", "", n); sub("[.]off$", "", n); print n, $2}' >"$out/classes.txt"
    "$D" classify "$store" --list "$out/classes.txt" --name growth >/dev/null
    meshes=$("$D" sql "$store" "SELECT count(*) FROM meshes" -f csv | tail -1)
    read -r secs peak <<<"$t"
    echo "$size: ingest of $((size - have)) meshes $secs s (peak $peak MB), $meshes meshes, $(mb "$store") MB"
    rows+=("| $size | ingest (+$((size - have))) | $secs | $peak | - | $(mb "$store") |")
    have=$size
  fi
  for mode in $modes; do
    [ "$mode" = with ] && [ "$size" -gt "$with_max" ] && continue
    cp "$store" "$out/run.db"
    case $mode in
    with) flags=(--profile-budget unlimited) ;;
    without) flags=(--profile-budget 0) ;;
    approx) flags=(--approx) ;;
    ivfpq) flags=(--approx --index ivfpq) ;;
    esac
    t=$(measure ${mode}_$size "$D" recompute "$out/run.db" --classification growth "${flags[@]}" ${RECOMPUTE_FLAGS:-})
    read -r secs peak <<<"$t"
    echo "$size: $mode $secs s, peak $peak MB, file $(mb "$store") -> $(mb "$out/run.db") MB"
    rows+=("| $size | $mode | $secs | $peak | $(mb "$store") | $(mb "$out/run.db") |")
    rm -f "$out/run.db"
  done
done
{
  echo "| meshes | step | seconds | peak MB | file before, MB | file after, MB |"
  echo "|---|---|---|---|---|---|"
  printf '%s\n' "${rows[@]}"
} >"$out/table.md"
echo
cat "$out/table.md"
