#!/usr/bin/env bash
# A descriptor metric learned on the database itself, measured so that no query is ever seen
# by the map that describes it (docs/retrieval.md "A metric learned on the database itself"):
# K-fold nested evaluation. The classification is split within every class into K folds
# (fold_cla.py); for each fold a map is learned from the other folds' labels alone
# (learn-projection on the plain store, the fold's meshes unclassified), the database is
# described with it (ingest --projection) and evaluated with the default settings, K = 3,
# strict protocol; every query then takes its row from the store whose map never saw it (its
# own fold's: merge_folds.py reads each map's record of its training meshes), and the merged
# rows are compared with the plain store's, paired over the queries (paired_matrices.py).
# Random selection: seeds 1-5, merged per seed, averaged per query.
# An analysis run by hand (per fold ~3 min on SHREC07, ~5 min on the PSB subset, 2 cores), not
# part of the suite; needs Debian's python3-numpy. Reuses OUT_DIR/plain.db when it is there.
#   research/nested_metric.sh BUILD_DIR MESH_DIR CLA OUT_DIR FOLDS [EVAL_OPTIONS...]
# e.g. ... build $DATA/psb-train/obj $DATA/psb-train/train-present.cla /tmp/nested-psb 2
#      ... build $DATA/psb-train/obj $DATA/psb-train/train-present.cla /tmp/nested-psb 2 --reverse-weight 0.25
set -euo pipefail
build=$1 meshes=$2 cla=$3 out=$4 folds=$5
extra=("${@:6}")
D=$build/cli/distinct
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3
cl=$(basename "$cla" .cla)
tag=k$folds$(printf '%s' "${extra[*]:-}" | tr -c 'A-Za-z0-9.' '_')
mkdir -p "$out"
fresh() { rm -f "$1" "$1-wal" "$1-shm"; "$D" init "$1" > /dev/null; }
"$py" "$here/fold_cla.py" "$cla" "$out/fold$folds" "$folds"
plain=$out/plain.db
if [ ! -f "$plain" ]; then
  fresh "$plain"
  "$D" ingest "$plain" "$meshes" --cla "$cla" | tail -1
  "$D" recompute "$plain" --classification "$cl" | tail -1
fi
"$D" eval "$plain" --classification "$cl" --k 3 --protocol strict --methods distinction "${extra[@]}" \
  --matrix "$out/plain_$tag" > "$out/plain_$tag.eval.txt"
merge=() random=()
for s in 1 2 3 4 5; do random[$s]=""; done
for f in $(seq 1 "$folds"); do
  "$D" classify "$plain" --cla "$out/fold${folds}_${f}_train.cla" --name "fold${folds}_${f}_train" > /dev/null
  proj=$out/fold${folds}_$f.proj db=$out/fold${folds}_$f.db
  if [ ! -f "$db" ]; then
    "$D" learn-projection "$plain" --classification "fold${folds}_${f}_train" --out "$proj" | tail -1
    fresh "$db"
    "$D" ingest "$db" "$meshes" --projection "$proj" --cla "$cla" | tail -1
    "$D" recompute "$db" | tail -1
  fi
  p=$out/${tag}_$f
  "$D" eval "$db" --k 3 --protocol strict --methods distinction "${extra[@]}" --matrix "$p" > "$p.eval.txt"
  merge+=("$db" "$p" "$p.distinction.K3.strict.f32")
  for s in 1 2 3 4 5; do
    "$D" eval "$db" --k 3 --protocol strict --methods random --seed "$s" "${extra[@]}" --matrix "${p}_s$s" > /dev/null
    random[$s]+=" $db ${p}_s$s ${p}_s$s.random.K3.strict.f32"
  done
done
"$py" "$here/merge_folds.py" "$out/$tag" "${merge[@]}" > /dev/null
seeds=()
for s in 1 2 3 4 5; do
  read -r -a parts <<< "${random[$s]}"
  "$py" "$here/merge_folds.py" "$out/${tag}_random_s$s" "${parts[@]}" > /dev/null
  seeds+=("$out/${tag}_random_s$s.f32")
done
echo "$folds-fold nested learned metric ${extra[*]:-}"
echo "the plain store with the same eval options (A) against the nested learned metric (B):"
"$py" "$here/paired_matrices.py" "$plain" "$out/plain_$tag" "$out/plain_$tag.distinction.K3.strict.f32" \
  "$out/$tag" "$out/$tag.f32" "$cl"
echo "distinction - random (seeds 1-5):"
"$py" "$here/paired_matrices.py" "$plain" "$out/${tag}_random_s1" "$(IFS=,; echo "${seeds[*]}")" \
  "$out/$tag" "$out/$tag.f32" "$cl"
