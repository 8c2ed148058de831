#!/bin/sh
# learn-projection and ingest --projection through the CLI on a small built-in database, and
# eval's note that a learned map may have seen the queries' labels (docs/retrieval.md "A metric
# learned on the database itself"): printed for the mapped store, not for the plain one.
#   tests/cli_learn_projection.sh CLI SCRATCH_DIR
set -e
cli=$1 d=$2/learn
rm -rf "$d"
"$cli" generate --database "$d" --per-class 3 --seed 3 > /dev/null
store() {  # store NAME [INGEST OPTIONS...]: the built-in meshes ingested, classified, recomputed
  db=$d/$1.db
  shift
  "$cli" init "$db" > /dev/null
  "$cli" ingest "$db" "$d/meshes" -n 8 "$@" > /dev/null
  "$cli" classify "$db" --list "$d/classes.txt" --name demo > /dev/null
  "$cli" recompute "$db" > /dev/null
}
store plain
"$cli" learn-projection "$d/plain.db" --out "$d/p.proj" --rank 16
store p --projection "$d/p.proj"
"$cli" sql "$d/p.db" "SELECT dimension FROM parameter_sets" -f csv
echo "mapped store:"
"$cli" eval "$d/p.db" --K 1 --methods distinction 2>&1
echo "plain store notes: $("$cli" eval "$d/plain.db" --K 1 --methods distinction 2>&1 | grep -c 'note:' || true)"
