#!/usr/bin/env bash
# The loadable extension in the stock sqlite3 shell (`.load`), and in Python's sqlite3 module
# (enable_load_extension), answering as `distinct sql` does on the same database: the nearest
# regions, the retrieval ranking and the scalar functions; bad input is an SQL error.
#   sql_extension_check.sh DISTINCT EXTENSION DB [PYTHON]
set -euo pipefail
D=$1 ext=$2 db=$3 py=${4:-}
region=$(sqlite3 "$db" "SELECT id FROM regions ORDER BY id LIMIT 1 OFFSET 40")
queries=(
  "SELECT rank, region_id, mesh, point_index, printf('%.9f', distance), method FROM similar_regions($region, 6)"
  "SELECT rank, region_id, printf('%.9f', distance) FROM similar_regions WHERE region = $region AND k = 4 AND scale = 1"
  "SELECT rank, mesh, class, printf('%.9f', cost) FROM retrieve('mug_03', 3, 8)"
  "SELECT printf('%.9f', hsd_distance(a.value, b.value)), printf('%.9f', hsd_norm(a.value)) FROM descriptors a, descriptors b WHERE a.region_id = $region AND b.region_id = $region + 1 AND a.scale_index = 0 AND b.scale_index = 0"
)
fail=0
for q in "${queries[@]}"; do
  shell=$(sqlite3 -csv "$db" ".load $ext" "$q")
  cli=$("$D" sql "$db" "$q" -f csv | tail -n +2 | tr -d '"')
  if [ "$shell" != "$(echo "$shell" | tr -d '"')" ]; then shell=$(echo "$shell" | tr -d '"'); fi
  if [ -z "$shell" ] || [ "$shell" != "$cli" ]; then
    echo "MISMATCH for: $q"; echo "sqlite3 shell:"; echo "$shell"; echo "distinct sql:"; echo "$cli"; fail=1
  else
    echo "same in the sqlite3 shell and distinct sql ($(echo "$shell" | wc -l) rows): $q"
  fi
done
# retrieve() ranks as `distinct query` does.
sql_ranking=$(sqlite3 "$db" ".load $ext" "SELECT mesh FROM retrieve('mug_03', 3, 8)")
query_ranking=$("$D" query "$db" --mesh mug_03 --k 3 --top 8 | awk '$1 ~ /^[0-9]+$/ { print $2 }')
if [ -z "$sql_ranking" ] || [ "$sql_ranking" != "$query_ranking" ]; then
  echo "retrieve() and distinct query differ:"; echo "$sql_ranking"; echo "--"; echo "$query_ranking"; fail=1
else
  echo "retrieve('mug_03') ranks as distinct query --mesh mug_03: $(echo $sql_ranking)"
fi
# Bad input in the shell: an error message, a non-zero exit, no crash.
if out=$(sqlite3 "$db" ".load $ext" "SELECT * FROM similar_regions(-5, 3)" 2>&1); then
  echo "a missing region was not an error: $out"; fail=1
else
  case "$out" in *"no region with id -5"*) echo "bad input is an SQL error: $out" ;; *) echo "unexpected: $out"; fail=1 ;; esac
fi
# A database without the store's schema: an error naming the file, no crash.
plain=$(mktemp -u).db
sqlite3 "$plain" "CREATE TABLE t(x); INSERT INTO t VALUES (1)"
if out=$(sqlite3 "$plain" ".load $ext" "SELECT * FROM similar_regions(1, 3)" 2>&1); then
  echo "a database without the schema was not an error: $out"; fail=1
else
  echo "a database without the schema is an SQL error: $out"
fi
rm -f "$plain"
if [ -n "$py" ]; then
  "$py" - "$ext" "$db" "$region" <<'PY' || fail=1
import sqlite3, sys
ext, db, region = sys.argv[1], sys.argv[2], int(sys.argv[3])
c = sqlite3.connect(db)
c.enable_load_extension(True)
c.load_extension(ext)
rows = c.execute("SELECT rank, region_id, mesh FROM similar_regions(?, 3)", (region,)).fetchall()
assert [r[0] for r in rows] == [1, 2, 3], rows
ranking = c.execute("SELECT mesh FROM retrieve('mug_03', 3, 3)").fetchall()
assert len(ranking) == 3, ranking
try:
    c.execute("SELECT * FROM similar_regions(?, 0)", (region,)).fetchall()
    raise SystemExit("k = 0 was accepted")
except sqlite3.OperationalError as e:
    assert "k must be 1 to" in str(e), e
print("python sqlite3: similar_regions", rows, "retrieve", [r[0] for r in ranking])
PY
fi
[ $fail = 0 ] && echo "extension check: ok"
exit $fail
