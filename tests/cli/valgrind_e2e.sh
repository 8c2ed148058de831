#!/usr/bin/env bash
# valgrind memcheck over a small end-to-end run of the CLI (docs/testing.md "Checks"):
#   tests/cli/valgrind_e2e.sh build/cli/distinct [SCRATCH]
# init, ingest, classify, recompute (exact and approximate), query, eval, export, render,
# simplify, sql; every step must be free of memcheck errors and definite leaks.
set -euo pipefail
distinct=$(realpath "$1")
scratch=${2:-/tmp/distinct_valgrind}
rm -rf "$scratch" && mkdir -p "$scratch" && cd "$scratch"
vg=(valgrind --quiet --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite
    --show-leak-kinds=definite --track-origins=yes)
for s in sphere torus box cup mug; do "$distinct" generate "$s" "$s.off" > /dev/null 2>&1; done
printf 'sphere round\ntorus round\nbox square\ncup vessel\nmug vessel\n' > kinds.txt
steps=(
  "init v.db"
  "ingest v.db sphere.off torus.off box.off cup.off mug.off -n 8 -j 2"
  "classify v.db --list kinds.txt"
  "recompute v.db -j 2"
  "recompute v.db --approx --neighbors 8 --checks 16"
  "status v.db"
  "query v.db --mesh mug --k 1 --top 3"
  "eval v.db --k 1 --methods distinction,random"
  "export v.db mug --out mug.ply"
  "render v.db mug --out mug.png --size 64x64"
  "simplify v.db mug --faces 200 --out mug_small.ply"
  "sql v.db 'SELECT count(*) FROM meshes'"
)
for step in "${steps[@]}"; do
  eval "set -- $step"
  echo "== distinct $step"
  "${vg[@]}" "$distinct" "$@" > out.txt 2> err.txt || { cat err.txt; echo "valgrind: distinct $step failed"; exit 1; }
done
echo "valgrind: ${#steps[@]} steps, no errors"
