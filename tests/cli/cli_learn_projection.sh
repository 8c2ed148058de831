#!/bin/sh
# learn-projection and ingest --projection through the CLI on small built-in databases, and
# eval's note on a learned map (docs/retrieval.md "A metric learned on the database itself"):
# for a map learned on these very meshes it counts the queries it saw, for a map learned on
# another database it says none, and the plain store gets no note.
#   tests/cli/cli_learn_projection.sh CLI SCRATCH_DIR
set -e
cli=$1 d=$2/learn
rm -rf "$d"
"$cli" generate --database "$d" --per-class 3 --seed 3 > /dev/null
"$cli" generate --database "$d/other" --per-class 3 --seed 4 > /dev/null
store() {  # store NAME DATABASE_DIR [INGEST OPTIONS...]: its meshes ingested, classified, recomputed
  db=$d/$1.db src=$2
  shift 2
  "$cli" init "$db" > /dev/null
  "$cli" ingest "$db" "$src/meshes" -n 8 "$@" > /dev/null
  "$cli" classify "$db" --list "$src/classes.txt" --name demo > /dev/null
  "$cli" recompute "$db" > /dev/null
}
store plain "$d"
store other "$d/other"
"$cli" learn-projection "$d/plain.db" --out "$d/p.proj" --rank 16
"$cli" learn-projection "$d/other.db" --out "$d/o.proj" --rank 16 > /dev/null
store p "$d" --projection "$d/p.proj"
store o "$d" --projection "$d/o.proj"
"$cli" sql "$d/p.db" "SELECT dimension, (SELECT count(*) FROM projection_training) AS trained FROM parameter_sets" -f csv
echo "own map:"
"$cli" eval "$d/p.db" --k 1 --methods distinction 2>&1
echo "other database's map:"
"$cli" eval "$d/o.db" --k 1 --methods distinction 2>&1 | grep 'note:'
echo "plain store notes: $("$cli" eval "$d/plain.db" --k 1 --methods distinction 2>&1 | grep -c 'note:' || true)"
