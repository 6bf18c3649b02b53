#!/bin/sh
# Runs the test binaries (or .sh scripts) given as arguments, then every
# tests/KIND/test_*.sh not already given, one at a time, each under a time limit.
# Exit status 0 = passed, 77 = skipped, anything else = failed. Ends with the
# line "N passed, N failed" (plus ", N skipped" when something was skipped)
# and exits non-zero if any failed.
#   B=build sh tests/run.sh build/tests/test_*
# Environment: B (build dir, default build), TEST_TIMEOUT (seconds, default 1800:
# a hang guard; the qemu cross runs took over 300 s and the sanitizer builds and
# runs (test_sanitize.sh) 650 s on a loaded 2-core machine),
# RUN_SCRIPTS=0 (only the arguments, not the tests/KIND/test_*.sh).

B=${B:-build}
export B
TEST_TIMEOUT=${TEST_TIMEOUT:-1800}
here=$(dirname "$0")

passed=0
failed=0
skipped=0
failed_names=

# timeout(1) where available: a hung test fails instead of hanging make.
if command -v timeout >/dev/null 2>&1; then
    limit="timeout $TEST_TIMEOUT"
else
    limit=
fi

run_one() {
    name=$1
    shift
    echo "== $name"
    $limit "$@"
    rc=$?
    case $rc in
    0)
        passed=$((passed + 1))
        echo "-- PASS $name"
        ;;
    77)
        skipped=$((skipped + 1))
        echo "-- SKIP $name"
        ;;
    *)
        failed=$((failed + 1))
        failed_names="$failed_names $name"
        if [ "$rc" -eq 124 ]; then
            echo "-- FAIL $name (timed out after ${TEST_TIMEOUT}s)"
        elif [ "$rc" -gt 128 ]; then
            echo "-- FAIL $name (killed by signal $((rc - 128)))"
        else
            echo "-- FAIL $name (exit $rc)"
        fi
        ;;
    esac
}

ran_scripts=
for t in "$@"; do
    case $t in
    *.o | *.so | *.d) continue ;;
    *.sh)
        ran_scripts="$ran_scripts $(basename "$t")"
        run_one "$(basename "$t")" sh "$t"
        continue
        ;;
    esac
    if [ ! -x "$t" ]; then
        failed=$((failed + 1))
        failed_names="$failed_names $t"
        echo "-- FAIL $t (missing or not executable)"
        continue
    fi
    run_one "$(basename "$t")" "$t"
done

for s in "$here"/*/test_*.sh; do
    [ "${RUN_SCRIPTS:-1}" = 0 ] && break
    [ -f "$s" ] || continue
    case " $ran_scripts " in
    *" $(basename "$s") "*) continue ;;
    esac
    run_one "$(basename "$s")" sh "$s"
done

echo
[ -n "$failed_names" ] && echo "failed:$failed_names"
if [ "$skipped" -gt 0 ]; then
    echo "$passed passed, $failed failed, $skipped skipped"
else
    echo "$passed passed, $failed failed"
fi
[ "$failed" -eq 0 ]
