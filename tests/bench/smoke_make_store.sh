#!/usr/bin/env bash
# Smoke run of make_princeton_size_store.sh (run by ctest): a stand-in for its inputs from the
# built-in database, a "PSB" folder of generated meshes (another seed, so not duplicates) with
# a train.cla in the PSB's layout, topped up to SIZE meshes.
#   tests/bench/smoke_make_store.sh BUILD_DIR DEMO_DB WORK_DIR
set -euo pipefail
build=$1 demo=$2 work=$3
D=$build/cli/distinct
here=$(cd "$(dirname "$0")" && pwd)
rm -rf "$work" && mkdir -p "$work/psb/obj"
"$D" generate --database "$work/gen" --per-class 1 --seed 5 > /dev/null
i=0 models=""
while read -r mesh cls; do
  cp "$work/gen/meshes/$mesh.off" "$work/psb/obj/m$i.off"
  models="$models$cls $i"$'\n'
  i=$((i + 1))
done < "$work/gen/classes.txt"
{
  echo "PSB 1"
  echo "$(echo -n "$models" | cut -d' ' -f1 | sort -u | wc -l) $i"
  for cls in $(echo -n "$models" | cut -d' ' -f1 | sort -u); do
    echo ""
    echo "$cls 0 $(echo -n "$models" | grep -c "^$cls ")"
    echo -n "$models" | awk -v c="$cls" '$1 == c { print $2 }'
  done
} > "$work/psb/train.cla"
have=$("$D" sql "$demo" "SELECT count(*) FROM meshes" -f csv | tail -1)
SIZE=$((have + 3)) SOURCE=demo bash "$here/make_princeton_size_store.sh" "$build" "$demo" "$work/psb" "$work/out.db"
"$D" classes "$work/out.db" --classification combined
