#!/usr/bin/env bash
# distinct-mpi (docs/mpi.md "Recompute over MPI"), run by ctest with 2 ranks:
#   mpi_test.sh setup     DISTINCT DISTINCT_MPI MPIEXEC WORK MESHES CLASSES
#   mpi_test.sh identical DISTINCT DISTINCT_MPI MPIEXEC WORK
#   mpi_test.sh kill      DISTINCT DISTINCT_MPI MPIEXEC WORK
#   mpi_test.sh free      DISTINCT DISTINCT_MPI MPIEXEC WORK
#   mpi_test.sh approx    DISTINCT DISTINCT_MPI MPIEXEC WORK [INDEX]
# setup: a 24-mesh database (4 per demo class, 64 points) without profiles or runs.
# identical: a 2-rank recompute equals the single-process one bit for bit (profile bytes,
#   scores, vertex maps), from scratch and after an added mesh, a removed one and a relabel.
# free: exact without stored profiles (--profile-budget 0, docs/scale.md): 2 ranks equal one
#   process (scores and kept ranks) from scratch and after an add, a remove and a relabel; and
#   a 2-rank run with rank 1 killed from outside mid-run leaves the database sound with nothing
#   of the run written, and the rerun completes to the single process's result.
# approx: `recompute --approx` is reproducible (issue 38 item 4): two runs on copies of one
#   store, and a 2-rank run (rank 1 searches half the queries), give the same scores, index
#   bytes and neighbour lists, also after an add and a remove; a 2-rank run with rank 1 killed
#   mid-search leaves the file sound without scores, and the rerun completes. INDEX: kmeans
#   (the default), or ivfpq (faiss's index sent to the ranks as its checked arrays; the kill,
#   which does not depend on the index, is left to the kmeans run).
# kill: a 2-rank run killed (first one rank, then the whole mpirun) keeps what it committed
#   and opens sound; resumed with 2 ranks and with 1 process it completes to the very result
#   of an uninterrupted single-process recompute.
set -euo pipefail
what=$1 distinct=$2 distinct_mpi=$3 mpiexec=$4 work=$5
mpi=("$mpiexec" -np 2 --oversubscribe)
[ "$(id -u)" -eq 0 ] && mpi+=(--allow-run-as-root)
base=$work/base.db

fail() { echo "FAIL: $*" >&2; exit 1; }

# Same profiles (bytes), scores (exact REAL equality, NULLs alike) and vertex maps.
same() {
  local a=$1 b=$2 d
  d=$(sqlite3 "$a" "attach '$b' as o;
    select (select count(*) from profiles) - (select count(*) from o.profiles);
    select count(*) from (select parameter_set_id, scale_index, mesh_id, target_id, mesh_hash, target_hash, distances
      from profiles except select parameter_set_id, scale_index, mesh_id, target_id, mesh_hash, target_hash, distances
      from o.profiles);
    select (select count(*) from distinctions) - (select count(*) from o.distinctions);
    select count(*) from distinctions x join o.distinctions y using (region_id, scale_index)
      where x.value is not y.value;
    select (select count(*) from vertex_maps) - (select count(*) from o.vertex_maps);
    select count(*) from (select mesh_id, scale_index, vertex_values from vertex_maps
      except select mesh_id, scale_index, vertex_values from o.vertex_maps);" | tr '\n' ' ')
  [ "$d" = "0 0 0 0 0 0 " ] || fail "$a and $b differ (profile rows, profiles differing, score rows, scores differing, map rows, maps differing: $d)"
  local n
  n=$(sqlite3 "$a" "select count(*) from profiles; select count(*) from distinctions where value is not null;" | tr '\n' ' ')
  echo "same: $a $b ($n profile rows, scores)"
}

flags=()
serial() { "$distinct" recompute "$1" --chunk-meshes 2 --store-vertex-maps ${flags[@]+"${flags[@]}"} >/dev/null; }
ranks() { "${mpi[@]}" "$distinct_mpi" recompute "$1" --chunk-meshes 2 --threads 1 --store-vertex-maps ${flags[@]+"${flags[@]}"}; }

# Without profiles: the same scores and maps (same), the same kept class-mate ranks, no profile.
same_free() {
  same "$1" "$2"
  local d
  d=$(sqlite3 "$1" "attach '$2' as o; select count(*) from run_ranks;
    select count(*) from (select mesh_id, ranks from run_ranks except select mesh_id, ranks from o.run_ranks);
    select count(*) from profiles; select count(*) from o.profiles;" | tr '\n' ' ')
  set -- $d
  [ "$1" -gt 0 ] && [ "$2" = 0 ] && [ "$3" = 0 ] && [ "$4" = 0 ] || fail "kept ranks or profiles differ (ranks rows, differing, profiles a, b: $d)"
}

# The pid of rank 1 of the run on database $1 (polled for up to 15 s; empty if there is none).
rank1_pid() {
  local p
  for _ in $(seq 1 300); do
    for p in $(pgrep -f "distinct-mpi recompute $1" || true); do
      tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx OMPI_COMM_WORLD_RANK=1 && { echo "$p"; return; }
    done
    sleep 0.05
  done
}

# The killed run (mpirun's pid $1) on database $2 failed, and no rank of it is left (mpirun
# ends the other ranks after a killed one).
killed_run_ended() {
  wait "$1" && fail "the run ended normally: it was not killed (its log: $(cat "$work/run.log"))"
  for _ in $(seq 1 300); do
    pgrep -f "distinct-mpi recompute $2" >/dev/null || break
    sleep 0.1
  done
  ! pgrep -f "distinct-mpi recompute $2" >/dev/null || fail "a rank outlived the kill by 30 s"
}

# A 2-rank run on database $1 with pause $2 ms (DISTINCT_MPI_TEST_DELAY_MS) and the recompute
# flags after it, rank 1 killed from outside 2 s in: the run ended, the file is sound, and it
# holds no score, no run and no profile.
kill_rank1_midrun() {
  local db=$1 delay=$2 group pid n
  shift 2
  rm -f "$work/run.log"
  DISTINCT_MPI_TEST_DELAY_MS=$delay setsid "${mpi[@]}" -x DISTINCT_MPI_TEST_DELAY_MS "$distinct_mpi" recompute "$db" \
    --threads 1 "$@" >"$work/run.log" 2>&1 &
  group=$!
  pid=$(rank1_pid "$db")
  [ -n "$pid" ] || fail "rank 1 not found: $(cat "$work/run.log")"
  sleep 2
  kill -9 "$pid"
  killed_run_ended "$group" "$db"
  [ "$(sqlite3 "$db" "pragma quick_check")" = ok ] || fail "$db is damaged after the kill"
  n=$(sqlite3 "$db" "select count(*) from distinctions; select count(*) from distinction_runs; select count(*) from profiles" | tr '\n' ' ')
  [ "$n" = "0 0 0 " ] || fail "the killed run left scores, runs or profiles: $n"
}

# One incremental step on a copy: add (a labelled mesh), remove, relabel.
step() {
  local db=$1
  case $2 in
  add) "$distinct" ingest "$db" "$work/extra.off" >/dev/null
       "$distinct" relabel "$db" extra cup --classification demo >/dev/null ;;
  remove) "$distinct" remove "$db" "$(awk 'NR == 1 {print $1}' "$work/classes.txt")" >/dev/null ;;
  relabel) "$distinct" relabel "$db" "$(awk 'NR == 2 {print $1}' "$work/classes.txt")" hammer \
             --classification demo >/dev/null ;;
  esac
}

case $what in
setup)
  meshes=$6 classes=$7
  rm -rf "$work" && mkdir -p "$work/meshes"
  for c in $(awk '{print $2}' "$classes" | sort -u); do
    for m in $(awk -v c="$c" '$2 == c {print $1}' "$classes" | head -4); do cp "$meshes/$m.off" "$work/meshes/"; done
  done
  for m in $(awk -v c=cup '$2 == c {print $1}' "$classes" | sed -n 5p); do cp "$meshes/$m.off" "$work/extra.off"; done
  awk 'NR == FNR {keep[$1] = 1; next} ($1 in keep)' <(ls "$work/meshes" | sed 's/[.]off$//') "$classes" >"$work/classes.txt"
  "$distinct" init "$base" >/dev/null
  "$distinct" ingest "$base" "$work/meshes" -n 64 >/dev/null
  "$distinct" classify "$base" --list "$work/classes.txt" --name demo
  ;;
approx)
  index=${6:-kmeans}
  aflags=(--approx --neighbors 32 --checks 128)
  [ "$index" = ivfpq ] && aflags=(--approx --index ivfpq --neighbors 32 --checks 4)
  for db in approx1 approx2 approx_ranks approx_killed; do cp "$base" "$work/$db.db"; done
  "$distinct" recompute "$work/approx1.db" "${aflags[@]}" >/dev/null
  "$distinct" recompute "$work/approx2.db" "${aflags[@]}" >/dev/null
  "${mpi[@]}" "$distinct_mpi" recompute "$work/approx_ranks.db" "${aflags[@]}" --threads 1 >/dev/null 2>"$work/ranks.err"
  # Rank 1 searched half of the queries and sent back its lists.
  grep -Eq "rank 1: [1-9][0-9]* chunks.* [0-9.]*[1-9][0-9.]* MB sent" "$work/ranks.err" ||
    fail "rank 1 searched nothing: $(cat "$work/ranks.err")"
  # Same scores, index bytes and neighbour lists.
  same_approx() {
    same "$1" "$2"
    local d
    d=$(sqlite3 "$1" "attach '$2' as o;
      select count(*) from ann_indexes;
      select count(*) from ann_indexes x join o.ann_indexes y using (parameter_set_id, scale_index)
        where x.index_data = y.index_data and x.index_sha256 = y.index_sha256 and x.slots = y.slots;
      select count(*) from ann_neighbor_lists;
      select count(*) from (select scale_index, search, mesh_id, index_points, lists from ann_neighbor_lists
        except select scale_index, search, mesh_id, index_points, lists from o.ann_neighbor_lists);" | tr '\n' ' ')
    set -- $d
    [ "$1" -gt 0 ] && [ "$1" = "$2" ] && [ "$3" -gt 0 ] && [ "$4" = 0 ] ||
      fail "$1 and $2: of $1 indexes $2 have the same bytes; of $3 list rows $4 differ"
  }
  for other in approx2 approx_ranks; do
    same_approx "$work/approx1.db" "$work/$other.db"
    echo "approx1 and $other: the same scores, index blobs and neighbour lists"
  done
  # Incremental steps (an added mesh's lists searched, the others merged; a removal's lists
  # searched again), 2 ranks against one process.
  for s in add remove; do
    for db in approx1 approx_ranks; do step "$work/$db.db" "$s"; done
    "$distinct" recompute "$work/approx1.db" "${aflags[@]}" >/dev/null
    "${mpi[@]}" "$distinct_mpi" recompute "$work/approx_ranks.db" "${aflags[@]}" --threads 1 >/dev/null 2>&1
    same_approx "$work/approx1.db" "$work/approx_ranks.db"
    echo "$s, approx with 2 ranks: the same scores, index blobs and neighbour lists"
  done
  [ "$index" = kmeans ] || exit 0
  # Rank 1 killed from outside while it holds its lists (a pause before it sends them): the
  # file is sound and holds no score; the rerun completes to one process's result.
  db=$work/approx_killed.db
  kill_rank1_midrun "$db" 20000 "${aflags[@]}"
  echo "rank 1 killed mid-search: the database is sound and holds no score"
  "${mpi[@]}" "$distinct_mpi" recompute "$db" "${aflags[@]}" --threads 1 >/dev/null 2>&1
  cp "$base" "$work/approx_reference.db"
  "$distinct" recompute "$work/approx_reference.db" "${aflags[@]}" >/dev/null
  same_approx "$work/approx_reference.db" "$db"
  echo "the rerun after the kill: the same scores, index blobs and neighbour lists as one process"
  ;;
identical)
  cp "$base" "$work/serial.db" && cp "$base" "$work/ranks.db"
  serial "$work/serial.db"
  ranks "$work/ranks.db"
  same "$work/serial.db" "$work/ranks.db"
  # Incremental steps, each with ranks against the same step in one process.
  for s in add remove relabel; do
    for db in serial ranks; do step "$work/$db.db" "$s"; done
    serial "$work/serial.db"
    out=$(ranks "$work/ranks.db")
    echo "$s with 2 ranks: $out"
    same "$work/serial.db" "$work/ranks.db"
  done
  # The ranks computed only what was missing: the relabel computed no profile pair.
  echo "$out" | grep -q "^24 meshes: 0 profile pairs computed" || fail "the relabel recomputed profiles: $out"
  ;;
kill)
  cp "$base" "$work/reference.db"
  serial "$work/reference.db"
  total=$(sqlite3 "$work/reference.db" "select count(*) from profiles")
  # Kills `victim` (rank1: that rank's process; all: mpirun and every rank) once the run has
  # committed some profiles and not all.
  killed_run() {
    local db=$1 victim=$2 n=0 pid
    rm -f "$work/run.log"
    DISTINCT_MPI_TEST_DELAY_MS=150 setsid "${mpi[@]}" -x DISTINCT_MPI_TEST_DELAY_MS "$distinct_mpi" recompute "$db" \
      --chunk-meshes 2 --threads 1 >"$work/run.log" 2>&1 &
    local group=$!
    for _ in $(seq 1 600); do
      n=$(sqlite3 "$db" "select count(*) from profiles" 2>/dev/null || echo 0)
      [ "$n" -gt 0 ] && break
      sleep 0.05
    done
    [ "$n" -gt 0 ] || fail "no profile was committed in 30 s: $(cat "$work/run.log")"
    if [ "$victim" = rank1 ]; then
      pid=$(rank1_pid "$db")
      [ -n "$pid" ] || fail "rank 1 not found"
      kill -9 "$pid"
    else
      # mpirun and every rank (OpenMPI may start ranks in process groups of their own).
      kill -9 -- "-$group" $(pgrep -f "distinct-mpi recompute $db" || true) 2>/dev/null || true
    fi
    killed_run_ended "$group" "$db"
    n=$(sqlite3 "$db" "select count(*) from profiles")
    [ "$n" -gt 0 ] && [ "$n" -lt "$total" ] || fail "after the kill $n of $total profile rows (expected some, not all)"
    [ "$(sqlite3 "$db" "pragma quick_check")" = ok ] || fail "$db is damaged after the kill"
    echo "killed ($victim) with $n of $total profile rows committed"
  }
  cp "$base" "$work/a.db"
  killed_run "$work/a.db" rank1
  ranks "$work/a.db"
  same "$work/reference.db" "$work/a.db"
  cp "$base" "$work/b.db"
  killed_run "$work/b.db" all
  serial "$work/b.db"
  same "$work/reference.db" "$work/b.db"
  ;;
free)
  flags=(--profile-budget 0)
  cp "$base" "$work/free_serial.db" && cp "$base" "$work/free_ranks.db"
  serial "$work/free_serial.db"
  out=$(ranks "$work/free_ranks.db")
  echo "$out" | grep -q "without stored profiles" || fail "the run kept profiles: $out"
  same_free "$work/free_serial.db" "$work/free_ranks.db"
  for s in add remove relabel; do
    for db in free_serial free_ranks; do step "$work/$db.db" "$s"; done
    serial "$work/free_serial.db"
    echo "$s with 2 ranks, no profiles: $(ranks "$work/free_ranks.db")"
    same_free "$work/free_serial.db" "$work/free_ranks.db"
  done
  # Rank 1 killed from outside while the ranks count (a pause after each tile makes the run
  # last ~15 s): nothing of the run is written (it commits once, at the end), the file is sound.
  cp "$base" "$work/free_reference.db" && cp "$base" "$work/free_killed.db"
  serial "$work/free_reference.db"
  kill_rank1_midrun "$work/free_killed.db" 50 --chunk-meshes 2 --profile-budget 0
  echo "rank 1 killed mid-run: the database is sound and holds nothing of the run"
  ranks "$work/free_killed.db" >/dev/null
  same_free "$work/free_reference.db" "$work/free_killed.db"
  ;;
*) fail "unknown case $what" ;;
esac
