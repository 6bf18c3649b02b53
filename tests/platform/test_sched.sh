#!/bin/sh
# The batch schedule of a 1024x1024 frame (M = 256, q = 4, one plane) from
# instruction counts (scripts/sched.sh, callgrind: no clock): one worker keeps
# the serial order (15 depth batches and 4 restoration passes per row, 75);
# with two, restoration rows run beside the next depth rows (stream.c,
# "batches") in at most 62 batches (20 at restore_q 2) and the speed-up the
# schedule allows stays above 1.78 (measured 1.829; 1.75 at restore_q 2,
# measured 1.792; main before it: 1.711 and 1.728).
#   B=build sh tests/platform/test_sched.sh
set -u
cd "$(dirname "$0")/../.."
B=${B:-build}
command -v valgrind >/dev/null 2>&1 || { echo "SKIP: valgrind not installed"; exit 77; }
[ -x "$B/dhpsf-bench" ] || make --no-print-directory "$B/dhpsf-bench" >/dev/null 2>&1 ||
  { echo "SKIP: $B/dhpsf-bench not built (needs FFTW: make deps-bench)"; exit 77; }
fail=0
# field VALUE of the line NAME in the output $1
get() { printf '%s\n' "$1" | awk -v n="$2" '$1 == n { print $2 }'; }
check() {   # what, value, op, bound
  if awk -v v="$2" -v b="$4" -v op="$3" 'BEGIN { exit !((op == "le" && v <= b) || (op == "ge" && v >= b) || (op == "eq" && v == b)) }'; then
    echo "ok   $1: $2 ($3 $4)"
  else
    echo "FAIL $1: $2, want $3 $4"; fail=1
  fi
}
one=$(B="$B" WORKERS=1 sh scripts/sched.sh) || { echo "FAIL: sched.sh, 1 worker"; exit 1; }
two=$(B="$B" sh scripts/sched.sh) || { echo "FAIL: sched.sh, 2 workers"; exit 1; }
rq2=$(B="$B" RESTORE_Q=2 sh scripts/sched.sh) || { echo "FAIL: sched.sh, restore_q 2"; exit 1; }
check "batches, one worker" "$(get "$one" sched_batches)" eq 75
check "batches, two workers" "$(get "$two" sched_batches)" le 62
check "two-worker bound" "$(get "$two" sched_speedup_bound_2w)" ge 1.78
check "batches, two workers, restore_q 2" "$(get "$rq2" rq2_sched_batches)" le 20
check "two-worker bound, restore_q 2" "$(get "$rq2" rq2_sched_speedup_bound_2w)" ge 1.75
exit $fail
