#!/usr/bin/env bash
# Exact recompute over MPI ranks (issue 20; docs/mpi.md "Recompute over MPI"): a from-scratch
# recompute of a store by `distinct recompute` (one process, the baseline) and by
# `mpirun -np N distinct-mpi recompute` for each N given, each on its own copy of the store
# without profiles or runs, in one session. Prints wall time, where rank 0's time goes (the
# serial part: reading, the kernel share it computes and its waiting, the writer, the
# ranking, vertex maps) and each rank's kernel / sending / waiting time, and checks that every
# copy ends with the very profiles and scores of the baseline.
#   tests/bench/bench_mpi.sh BUILD_DIR STORE CLASSIFICATION [N ...]      (default N: 1 2)
# STORE: a database after ingest + classify (its profiles and runs, if any, are not used).
# RECOMPUTE_FLAGS are passed to every recompute (e.g. --profile-budget 0: without profiles;
# --approx: the approximate mode, its searches split over the ranks). Each copy also loses its
# FLANN indexes and neighbour lists, so that every run starts from scratch.
set -euo pipefail
build=$1 src=$2 cla=$3
shift 3
ranks=("$@")
[ ${#ranks[@]} -gt 0 ] || ranks=(1 2)
D=$build/cli/distinct M=$build/cli/distinct-mpi
mpirun=${MPIEXEC:-mpirun}
# --bind-to none: OpenMPI binds each of 2 or fewer ranks to one core by default, which would
# leave a lone rank's second thread without a core of its own.
mpi_flags=(--oversubscribe --bind-to none)
[ "$(id -u)" -eq 0 ] && mpi_flags+=(--allow-run-as-root)
work=$(mktemp -d "${TMPDIR:-/tmp}/bench_mpi.XXXXXX")
trap 'rm -rf "$work"' EXIT

sqlite3 "$src" "pragma quick_check" >/dev/null  # warm the page cache for the first copy
fresh_copy() {
  cp "$src" "$1"
  sqlite3 "$1" "pragma foreign_keys = on; delete from profiles; delete from distinction_runs;
    delete from ann_indexes; delete from ann_neighbor_lists; delete from ann_removed_points;"
}
field() { sed -n "s/.*\"$2\":\([0-9.e+-]*\).*/\1/p" "$1"; }

# label, output json, stderr file, command...: wall seconds into $work/wall
timed() {
  local out=$1 err=$2
  shift 2
  local t0 t1
  t0=$(date +%s.%N)
  "$@" >"$out" 2>"$err"
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.2f", b - a }' >"$work/wall"
}

fresh_copy "$work/base.db"
timed "$work/base.json" "$work/base.err" "$D" recompute "$work/base.db" --classification "$cla" --json ${RECOMPUTE_FLAGS:-}
base_wall=$(cat "$work/wall")
printf "store %s: %s meshes, classification %s\n" "$src" "$(field "$work/base.json" meshes)" "$cla"
printf "%-22s %8s %6s | rank 0: %7s %7s %7s %7s %7s %7s %7s %7s\n" run "wall s" "ratio" "read" "kernel" "writes" "waited" "scores" \
  "maps" "index" "search"
row() {
  local label=$1 json=$2 wall=$3
  awk -v l="$label" -v w="$wall" -v b="$base_wall" -v r="$(field "$json" descriptor_read_seconds)" \
    -v pr="$(field "$json" profile_read_seconds)" -v k="$(field "$json" kernel_seconds)" \
    -v wr="$(field "$json" profile_write_seconds)" -v wt="$(field "$json" profile_write_wait_seconds)" \
    -v s="$(field "$json" score_seconds)" -v vm="$(field "$json" vertex_map_seconds)" \
    -v ai="$(field "$json" ann_index_seconds)" -v as="$(field "$json" ann_search_seconds)" \
    'BEGIN { printf "%-22s %8.2f %5.2fx | rank 0: %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f %7.2f\n", l, w, w / b, r + pr, k, wr, wt,
             s - vm, vm, ai, as }'
}
row "distinct (1 process)" "$work/base.json" "$base_wall"
for n in "${ranks[@]}"; do
  fresh_copy "$work/r$n.db"
  timed "$work/r$n.json" "$work/r$n.err" "$mpirun" -np "$n" "${mpi_flags[@]}" "$M" recompute "$work/r$n.db" \
    --classification "$cla" --json ${RECOMPUTE_FLAGS:-}
  row "distinct-mpi, $n rank$([ "$n" -gt 1 ] && echo s)" "$work/r$n.json" "$(cat "$work/wall")"
  sed -n 's/^distinct-mpi: /    /p' "$work/r$n.err"
  d=$(sqlite3 "$work/base.db" "attach '$work/r$n.db' as o;
    select (select count(*) from (select scale_index, mesh_id, target_id, distances from profiles
      except select scale_index, mesh_id, target_id, distances from o.profiles))
    + (select count(*) from distinctions x join o.distinctions y using (region_id, scale_index)
       where x.value is not y.value)
    + abs((select count(*) from profiles) - (select count(*) from o.profiles));")
  [ "$d" = 0 ] && echo "    profiles and scores identical to the single process's" ||
    { echo "    DIFFERS from the single process's ($d rows)"; exit 1; }
  rm -f "$work/r$n.db"
done
echo "(read: descriptors and stored profiles; kernel: rank 0's own chunks plus its waits for the others'; writes: profile rows on the writer thread, waited: what the kernel waited for them; scores: ranking and writing the run; maps: vertex maps; --approx: index: building, loading and storing FLANN indexes, search: the searches (rank 0's share and its waits for the others'), merges and scoring)"
