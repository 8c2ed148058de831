#!/usr/bin/env bash
# Issue 19 item 4, the K = 1 gap to the paper (docs/retrieval.md "The K = 1 gap"): the strict and paper
# K = 1 rows of distinction, random (3 seeds) and the oracle, --plain, for
#  * each scale of an existing store (--k1-scale) and the square root (--sqrt), and
#  * descriptor variants at scale 1 alone, each a fresh store: GEDT Gaussian half and twice
#    as wide (--sigma), descriptors not normalised (--no-normalize), the paper's one fine grid
#    (--grid-scale 0.25).
# An analysis run by hand (SHREC07 ~10 min, the PSB subset ~20 min), not part of the suite.
#   research/k1_ablation.sh BUILD_DIR STORE MESH_DIR CLA OUT_DIR
# STORE: an ingested, classified, recomputed store of MESH_DIR with the default parameters.
set -euo pipefail
build=$1 store=$2 meshes=$3 cla=$4 out=$5
D=$build/cli/distinct
mkdir -p "$out"
row() { "$D" eval "$1" --methods distinction,random,oracle --k 1 --plain --seeds 3 "${@:2}"; }
for s in 0.25 0.5 1 2; do row "$store" --k1-scale "$s" > "$out/scale$s.txt"; done
row "$store" --sqrt > "$out/sqrt.txt"
for v in "sigma1.41:--sigma 1.41421" "sigma5.66:--sigma 5.65685" "raw:--no-normalize" "fine:--grid-scale 0.25"; do
  name=${v%%:*}
  read -r -a flags <<< "${v#*:}"
  db=$out/$name.db
  rm -f "$db" "$db-wal" "$db-shm"
  "$D" init "$db" > /dev/null
  "$D" ingest "$db" "$meshes" -s 1 "${flags[@]}" | tail -1
  "$D" classify "$db" --cla "$cla" --name variant > /dev/null
  "$D" recompute "$db" | tail -1
  row "$db" > "$out/$name.txt"
done
grep -H "distinction - random K=1 strict" "$out"/*.txt
