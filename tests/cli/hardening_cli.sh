#!/usr/bin/env bash
# Regression tests of the command line for the bugs of issue 12 (numbered as there; the list
# with each guard is in tests/fuzz/README.md). Usage: hardening_cli.sh CASE DISTINCT SCRATCH
# Each case exits 0 when the behaviour is right and prints what was wrong otherwise.
source "$(dirname "$0")/cli_cases.sh"
small_db() {  # small_db NAME: a database with three classified meshes (two classes)
  "$distinct" init "$1" > /dev/null || exit 1
  for s in sphere torus box; do "$distinct" generate "$s" "$s.off" > /dev/null 2>&1 || exit 1; done
  "$distinct" ingest "$1" sphere.off torus.off -n 8 --class round > /dev/null || exit 1
  "$distinct" ingest "$1" box.off --class square > /dev/null || exit 1
}

case "$case_name" in
  usage_exit_2)  # bug 4: usage errors exit 2, as documented, not CLI11's 105/106/109
    expect 2 "$distinct" ls
    expect 2 "$distinct" nosuchcommand
    expect 2 "$distinct" describe x.off --points abc
    expect 2 "$distinct" ls a.db --nosuchflag
    expect 2 "$distinct"
    expect 0 "$distinct" --help
    expect 0 "$distinct" --version
    ;;

  full_output)  # bug 5: a failed write to standard output fails the command
    [ -c /dev/full ] || { echo "no /dev/full here"; exit 77; }
    small_db s.db
    for cmd in "ls s.db" "status s.db" "classes s.db" "sql s.db SELECT\ 1" "recompute s.db"; do
      eval "set -- $cmd"
      "$distinct" "$@" > /dev/full 2> err.txt
      rc=$?
      [ $rc -eq 1 ] || fail "distinct $cmd > /dev/full exited $rc"
      need_in err.txt "cannot write the output"
    done
    "$distinct" generate cup cup.off > /dev/null 2>&1
    "$distinct" ingest s.db cup.off > /dev/full 2> err.txt
    [ $? -eq 1 ] || fail "ingest > /dev/full did not fail"
    # ... while what it stored is kept: the output failed, not the ingest.
    [ "$("$distinct" sql s.db "SELECT count(*) FROM meshes" -f csv | tail -1)" = 4 ] || fail "ingest lost its mesh"
    "$distinct" describe cup.off -n 2 > /dev/full 2> err.txt
    [ $? -eq 1 ] || fail "describe > /dev/full did not fail"
    ;;

  partial_files)  # bug 5: no half-written file is left behind by a write that fails
    "$distinct" generate mug mug.off > /dev/null 2>&1
    # A file-size limit makes every write past 16 KiB fail (EFBIG), as a full disk would.
    bash -c "ulimit -f 16; trap '' XFSZ; exec \"$distinct\" describe mug.off -n 64 -o desc.csv" 2> err.txt
    [ $? -eq 1 ] || fail "describe past the size limit did not fail"
    need_in err.txt "desc.csv"
    [ ! -e desc.csv ] && [ ! -e desc.csv.part ] || fail "describe left a partial file: $(ls)"
    "$distinct" describe mug.off -n 1 -s 1 -o small.csv 2> /dev/null || fail "describe of a small file failed"
    bash -c "ulimit -f 16; trap '' XFSZ; exec \"$distinct\" describe mug.off -n 64 -o small.csv" 2> /dev/null
    [ "$(head -1 small.csv | cut -c1-5)" = scale ] && [ "$(wc -l < small.csv)" -eq 2 ] ||
      fail "a failed describe damaged the file it would have replaced"
    bash -c "ulimit -f 1; trap '' XFSZ; exec \"$distinct\" generate torus torus.off" 2> err.txt
    [ $? -eq 1 ] || fail "generate past the size limit did not fail"
    [ ! -e torus.off ] && [ ! -e torus.off.part ] || fail "generate left a partial file: $(ls)"
    bash -c "ulimit -f 8; trap '' XFSZ; exec \"$distinct\" init full.db" 2> err.txt
    [ $? -eq 1 ] || fail "init past the size limit did not fail"
    need_in err.txt "File too large"
    ls full.db* > /dev/null 2>&1 && fail "init on a full disk left a database file: $(ls)"
    ;;

  readonly_wal)  # bug 6: reading a WAL database in a directory this user cannot write
    small_db s.db
    mkdir ro ro2
    cp s.db ro/s.db
    # A database with a write-ahead log still holding commits (its writer still running).
    sqlite3 s.db "PRAGMA wal_autocheckpoint = 0;" "INSERT INTO meta (key, value) VALUES ('probe', '1');" \
      ".shell cp s.db ro2/s.db && cp s.db-wal ro2/s.db-wal"
    chmod 555 ro ro2
    chmod 644 ro/s.db ro2/s.db ro2/s.db-wal
    as_reader=()
    if [ "$(id -u)" -eq 0 ]; then
      command -v setpriv > /dev/null || { echo "root without setpriv: cannot drop the write permission"; exit 77; }
      chmod o+rx "$3" "$scratch"
      as_reader=(setpriv --reuid=65534 --regid=65534 --clear-groups)
    fi
    "${as_reader[@]}" "$distinct" ls ro/s.db > out.txt 2> err.txt || fail "ls in a read-only directory: $(cat err.txt)"
    need_in out.txt sphere
    "${as_reader[@]}" "$distinct" status ro/s.db > out.txt 2> err.txt || fail "status in a read-only directory: $(cat err.txt)"
    "${as_reader[@]}" "$distinct" sql ro/s.db "SELECT count(*) FROM meshes" -f csv > out.txt 2> err.txt
    [ "$(tail -1 out.txt)" = 3 ] || fail "sql in a read-only directory: $(cat out.txt err.txt)"
    [ ! -e ro/s.db-shm ] || fail "a reader created a -shm file"
    "${as_reader[@]}" "$distinct" ls ro2/s.db > out.txt 2> err.txt
    [ $? -eq 1 ] || fail "ls of a WAL database with a log it cannot read did not fail"
    need_in err.txt "write-ahead log"
    need_in err.txt "directory"
    chmod 755 ro ro2
    ;;

  utf8_json)  # bug 8: JSON output is valid UTF-8 whatever bytes a file name holds
    "$distinct" init u.db > /dev/null
    "$distinct" generate mug m.off > /dev/null 2>&1
    bad=$(printf 'bad\377\376name.off')
    cp m.off "$bad"
    "$distinct" ingest u.db "$bad" -n 2 > /dev/null 2>&1 || fail "ingest of a file with a non-UTF-8 name failed"
    "$distinct" ls u.db --json > ls.json || fail "ls --json failed"
    "$distinct" sql u.db "SELECT name, source_path, 1e999 AS big FROM meshes" -f json > sql.json || fail "sql -f json failed"
    for f in ls.json sql.json; do
      iconv -f UTF-8 -t UTF-8 "$f" > /dev/null 2>&1 || fail "$f is not valid UTF-8: $(od -c "$f" | head -3)"
      need_in "$f" 'bad\ufffd\ufffdname'
    done
    need_in sql.json '"big":"Inf"'
    ;;

  bad_options)  # bug 9: out-of-range values refused; classifications not created or bumped by accident
    small_db s.db
    expect 2 "$distinct" ingest s.db box.off --seed -1
    need_in err.txt "--seed"
    expect 2 "$distinct" ingest s.db box.off --scales 1e30
    expect 2 "$distinct" describe box.off --points 16385
    expect 2 "$distinct" describe box.off --seed -1
    expect 2 "$distinct" query s.db --mesh sphere --top -1   # every unsigned option refuses "-"
    expect 2 "$distinct" recompute s.db --sigma 1e30
    expect 1 "$distinct" relabel s.db sphere square --classification defualt
    need_in err.txt "no classification named 'defualt'"
    [ "$("$distinct" sql s.db "SELECT count(*) FROM classifications" -f csv | tail -1)" = 1 ] || fail "a typo made a classification"
    expect 0 "$distinct" relabel s.db sphere square --classification other --create
    printf 'sphere round\ntorus round\nbox square\n' > kinds.txt
    expect 0 "$distinct" classify s.db --list kinds.txt
    v1=$("$distinct" sql s.db "SELECT version FROM classifications WHERE name = 'kinds'" -f csv | tail -1)
    expect 0 "$distinct" classify s.db --list kinds.txt
    need_in out.txt "nothing changed"
    v2=$("$distinct" sql s.db "SELECT version FROM classifications WHERE name = 'kinds'" -f csv | tail -1)
    [ "$v1" = "$v2" ] || fail "an identical import bumped the version $v1 -> $v2"
    ;;

  remove_twice)  # bug 7
    "$distinct" init r.db > /dev/null
    "$distinct" generate sphere 1.off > /dev/null 2>&1
    "$distinct" ingest r.db 1.off -n 2 > /dev/null
    expect 0 "$distinct" remove r.db 1 1
    need_in out.txt "removed 1 meshes"
    ;;

  two_ingests)  # bug 2: two processes ingesting the same files into a fresh database
    for s in sphere torus box cup mug; do "$distinct" generate "$s" "$s.off" > /dev/null 2>&1; done
    for round in 1 2 3; do
      rm -f t.db t.db-wal t.db-shm
      "$distinct" init t.db > /dev/null
      "$distinct" ingest t.db sphere.off torus.off box.off cup.off mug.off -n 8 > a.txt 2>&1 &
      a=$!
      "$distinct" ingest t.db sphere.off torus.off box.off cup.off mug.off -n 8 > b.txt 2>&1 &
      b=$!
      wait $a || fail "round $round: the first ingest failed: $(cat a.txt)"
      wait $b || fail "round $round: the second ingest failed: $(cat b.txt)"
      [ "$("$distinct" sql t.db "SELECT count(*) FROM meshes" -f csv | tail -1)" = 5 ] || fail "round $round: not 5 meshes"
      [ "$("$distinct" sql t.db "SELECT count(*) FROM parameter_sets" -f csv | tail -1)" = 1 ] || fail "round $round: parameter sets"
      [ "$("$distinct" sql t.db "SELECT count(*) FROM regions" -f csv | tail -1)" = 40 ] || fail "round $round: regions"
    done
    ;;

  wait_for_writer)  # a writer waits for the write lock longer than the old 10 s timeout
    small_db s.db
    "$distinct" generate cup cup.off > /dev/null 2>&1
    sqlite3 s.db "BEGIN IMMEDIATE;" ".shell sleep 11" "COMMIT;" &
    holder=$!
    sleep 0.5
    start=$(date +%s)
    "$distinct" ingest s.db cup.off > out.txt 2> err.txt || fail "ingest behind a held lock failed: $(cat err.txt)"
    took=$(( $(date +%s) - start ))
    wait $holder
    [ "$took" -ge 10 ] || fail "ingest did not wait for the lock (took ${took} s)"
    need_in err.txt "waiting for"
    # An ingest during a recompute: both complete; the next recompute brings the new mesh in.
    for i in 1 2 3 4 5 6; do "$distinct" generate torus "t$i.off" > /dev/null 2>&1; done
    "$distinct" recompute s.db > rec.txt 2>&1 &
    rec=$!
    "$distinct" ingest s.db t1.off --keep-duplicates --class round > ing.txt 2>&1 || fail "ingest during recompute: $(cat ing.txt)"
    wait $rec || fail "recompute during ingest: $(cat rec.txt)"
    "$distinct" recompute s.db > /dev/null 2>&1 || fail "the recompute after both failed"
    "$distinct" status s.db > st.txt || fail "status after both failed"
    need_in st.txt ": fresh"
    ;;

  *) echo "unknown case $case_name"; exit 2 ;;
esac

finish
