# Sourced by the command-line regression scripts (hardening_cli.sh, edges_cli.sh), called as
# SCRIPT CASE DISTINCT SCRATCH: sets case_name and distinct, works in SCRATCH/CASE (made
# empty), and gives fail, expect and need_in; the script ends with `finish`.
set -uo pipefail
case_name=$1
distinct=$2
scratch=$3/$case_name
rm -rf "$scratch"
mkdir -p "$scratch"
cd "$scratch" || exit 1

fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
# expect CODE CMD...: runs CMD (stdout to out.txt, stderr to err.txt), checks its exit code.
expect() {
  local want=$1
  shift
  "$@" > out.txt 2> err.txt
  local got=$?
  [ "$got" -eq "$want" ] || fail "'$*' exited $got, expected $want: $(head -c 300 err.txt)"
}
need_in() {  # need_in FILE TEXT
  grep -qF -- "$2" "$1" || fail "$1 lacks '$2': $(head -c 400 "$1")"
}
finish() {  # exits 0 with "ok: CASE" when no check failed, else 1
  [ "$fails" -eq 0 ] || exit 1
  echo "ok: $case_name"
  exit 0
}
