#!/bin/bash
# Does a change leave the figures alone? Fresh SHREC07 and PSB-train stores built and
# recomputed by one `distinct` binary, two meshes then removed and recomputed incrementally,
# every region's distinction dumped (by mesh name and point, not ids: a fresh ingest numbers
# meshes in the order its workers finish) and `eval --seeds 2 --against-plain` printed. Run it
# with the old and the new binary and compare the OUT directories:
#   bash research/identity.sh OLD/bin/distinct /tmp/id/old DATA
#   bash research/identity.sh NEW/bin/distinct /tmp/id/new DATA
#   cmp /tmp/id/old/shrec.scores.txt /tmp/id/new/shrec.scores.txt   (scores2, psb.* likewise)
# DATA: where ../shared/data/unpack.sh unpacked (shrec07/, psb-train/). The eval's bootstrap
# intervals follow the query order, so compare evals of copies of one store:
#   cp OUT/shrec.db a.db; cp OUT/shrec.db b.db; OLD eval a.db ...; NEW eval b.db ...
set -euo pipefail
BIN=$1; OUT=$2; DATA=$3; mkdir -p "$OUT"
for name in shrec psb; do
  db=$OUT/$name.db; rm -f "$db"*
  if [ $name = shrec ]; then src=$DATA/shrec07/off; cla=$DATA/shrec07/shrec07.cla
  else src=$DATA/psb-train/obj; cla=$DATA/psb-train/train-present.cla; fi
  dump() {
    sqlite3 "$db" "SELECT mesh, classification, class, measure, method, point_index, x, y, z, scale_index, distinction
                   FROM region_distinctions" | sort > "$1"
  }
  "$BIN" init "$db" > /dev/null
  "$BIN" ingest "$db" "$src" --cla "$cla" > "$OUT/$name.ingest.txt" 2>&1
  "$BIN" recompute "$db" > "$OUT/$name.recompute.txt" 2>&1
  dump "$OUT/$name.scores.txt"
  "$BIN" eval "$db" --seeds 2 --against-plain > "$OUT/$name.eval.txt" 2> "$OUT/$name.eval.err"
  victims=$(sqlite3 "$db" "SELECT name FROM meshes ORDER BY name LIMIT 2 OFFSET 7" | tr '\n' ' ')
  "$BIN" remove "$db" $victims > /dev/null
  "$BIN" recompute "$db" > "$OUT/$name.recompute2.txt" 2>&1
  dump "$OUT/$name.scores2.txt"
done
echo "$OUT: shrec.* and psb.* written"
