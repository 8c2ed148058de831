#!/usr/bin/env bash
# The retrieval surface of issue 39: short help, the research settings apart, removed options
# saying where they went, bad values naming their option. Usage:
#   surface_cli.sh CASE DISTINCT SCRATCH
source "$(dirname "$0")/cli_cases.sh"
options_in() { grep -cE '^  -' "$1"; }  # option lines of a --help text

case "$case_name" in
  help)  # at most 20 options in each --help; the research settings only under --help-research
    for cmd in eval query; do
      expect 0 "$distinct" "$cmd" --help
      n=$(options_in out.txt)
      [ "$n" -le 20 ] || fail "$cmd --help lists $n options"
      grep -q -- "--centroid-weight" out.txt && fail "$cmd --help lists a research setting"
      need_in out.txt "--plain"
      need_in out.txt "--help-research"
      need_in out.txt "--k "
      expect 0 "$distinct" "$cmd" --help-research
      need_in out.txt "Research settings"
      need_in out.txt "--centroid-weight"
      need_in out.txt "--no-calibrate"
      grep -q -- "--target-weight" out.txt && fail "$cmd --help-research lists a removed option"
    done
    ;;
  removed)  # each removed option is an error (exit 2) that says where it went
    for args in "eval x.db --K 3:spelled --k" "query x.db --mesh m --fused:default now" \
                "query x.db --mesh m --target-weight 0.5:removed" "eval x.db --query-predict class-margin:removed" \
                "eval x.db --query-regions 10:removed" "query x.db --mesh m --no-fallback:removed" \
                "eval x.db --calibrate:calibration is the default"; do
      expect 2 "$distinct" ${args%%:*}
      need_in err.txt "${args##*:}"
    done
    ;;
  bad_values)  # a research setting's bad value names the option
    expect 2 "$distinct" query x.db --mesh m --centroid-weight -2
    need_in err.txt "--centroid-weight: Value -2 not in range"
    expect 2 "$distinct" query x.db --mesh m --predicted-by foo
    need_in err.txt "--predicted-by: foo not in"
    expect 2 "$distinct" eval x.db --budgets -1 --out o
    need_in err.txt "--budgets: Value -1 not in range"
    expect 2 "$distinct" eval x.db --k 0
    need_in err.txt "--k: Value 0 not in range"
    ;;
  *) fail "no case $case_name" ;;
esac
finish
