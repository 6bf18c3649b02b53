#!/bin/sh
# Runs cross-built test programs under qemu-user (make check-cross, mk/cross.mk).
#   sh scripts/run-cross.sh NAME QEMU SYSROOT LOGDIR TEST...
# QEMU "native" runs the programs directly (the host's own build).
# One line per test (the full output goes to LOGDIR/TEST.log and is shown
# when the test fails; the golden test's measurements are always shown).
# Exit status 0 = passed, 77 = skipped, anything else = failed; ends with
# "NAME: N passed, N failed" and exits non-zero if any failed.
# Environment: TEST_TIMEOUT (seconds per test, default 300).
set -u
name=$1 qemu=$2 sysroot=$3 logs=$4
shift 4
if [ "$qemu" = native ]; then
  qemu=
elif ! command -v "$qemu" >/dev/null 2>&1; then
  echo "$name: $qemu not installed (apt-get install --no-install-recommends qemu-user)" >&2
  exit 1
fi
# for dynamically linked builds (CROSS_LDFLAGS=): the target's loader and libc
export QEMU_LD_PREFIX=$sysroot
limit=
command -v timeout >/dev/null 2>&1 && limit="timeout ${TEST_TIMEOUT:-300}"
mkdir -p "$logs"
passed=0 failed=0 skipped=0 failed_names=
for t in "$@"; do
  base=$(basename "$t")
  log=$logs/$base.log
  start=$(date +%s)
  $limit $qemu "$t" >"$log" 2>&1
  rc=$?
  secs=$(( $(date +%s) - start ))
  case $rc in
  0) passed=$((passed + 1)); echo "-- PASS $name $base (${secs}s)" ;;
  77) skipped=$((skipped + 1)); echo "-- SKIP $name $base" ;;
  *) failed=$((failed + 1)); failed_names="$failed_names $base"
     echo "-- FAIL $name $base (exit $rc, ${secs}s); output:"; sed -e 's/^/   /' "$log" ;;
  esac
  if [ "$base" = test_golden ] && [ "$rc" = 0 ]; then
    grep -E '^(golden vectors|tile|frame)' "$log" | sed -e 's/^/   /'
  fi
done
[ -n "$failed_names" ] && echo "$name failed:$failed_names"
if [ "$skipped" -gt 0 ]; then
  echo "$name: $passed passed, $failed failed, $skipped skipped"
else
  echo "$name: $passed passed, $failed failed"
fi
[ "$failed" -eq 0 ]
