#!/bin/sh
# One set of make check-sanitize (mk/sanitize.mk): builds the library, the
# given unit tests and targets with sanitizer flags in SAN_B through the top
# Makefile, runs the unit tests and the shell tests one at a time (each under
# TEST_TIMEOUT, default 900 s, as tests/run.sh), and fails if any test fails
# or any sanitizer wrote a report.
# Environment (set by mk/sanitize.mk): SAN_NAME, SAN_B, SAN_FIXED, SAN_CFLAGS,
# SAN_LDFLAGS, SAN_UNIT (test names), SAN_SCRIPTS (tests/*/test_*.sh),
# SAN_TARGETS (more make targets; @B@ stands for SAN_B), SAN_PENDING (FILE:LINE
# of known library reports awaiting their fix), MAKE, KISSFFT_DIR.
# Each test's reports go to SAN_B/reports/TEST/report.PID (log_path): a report
# in a program a test expects to fail still fails the test. A test stopped only
# by reports at SAN_PENDING locations is listed as PENDING, not failed; an
# entry of SAN_PENDING that no report names any more fails the set (remove it).
set -u
name=$SAN_NAME
b=$SAN_B
make=${MAKE:-make}
start=$(date +%s)
# the Makefile does not track flags: a set built with other flags starts afresh
stamp="CFLAGS=$SAN_CFLAGS LDFLAGS=$SAN_LDFLAGS FIXED=$SAN_FIXED"
if [ -d "$b" ] && [ "$(cat "$b/flags" 2>/dev/null)" != "$stamp" ]; then
    rm -rf "$b"
fi
mkdir -p "$b"
echo "$stamp" >"$b/flags"
logs=$(cd "$b" && pwd)/reports
rm -rf "$logs"
mkdir -p "$logs"

jobs=$(nproc 2>/dev/null || echo 2)
# called from a make recipe: drop the caller's jobserver and -j, use our own -j
MAKEFLAGS=$(printf '%s' "${MAKEFLAGS:-}" | sed -e 's/--jobserver-[a-z]*=[^ ]*//g' -e 's/\(^\| \)-j[0-9]*//g')
export MAKEFLAGS

tests=
for t in $SAN_UNIT; do tests="$tests $b/tests/$t"; done
targets=$(printf '%s' "$SAN_TARGETS" | sed -e "s|@B@|$b|g")

echo "== sanitize $name: building in $b ($SAN_CFLAGS)"
# GST=0: the GStreamer plugin is not part of these sets (its link rule,
# mk/gstreamer.mk, takes no CFLAGS/LDFLAGS, so it cannot link the runtime)
# shellcheck disable=SC2086
if ! $make --no-print-directory -j"$jobs" GST=0 B="$b" FIXED="$SAN_FIXED" KISSFFT_DIR="${KISSFFT_DIR:-build/kissfft}" \
    CFLAGS="$SAN_CFLAGS" CXXFLAGS="$SAN_CFLAGS" LDFLAGS="$SAN_LDFLAGS" $targets $tests >"$b/build.log" 2>&1; then
    tail -40 "$b/build.log"
    echo "sanitize $name: the build failed (log: $b/build.log)"
    exit 1
fi
built=$(date +%s)

# halt_on_error: the first report ends the program (UBSan: with
# -fno-sanitize-recover=all too). verify_asan_link_order=0: the CLI tests
# LD_PRELOAD their fakes (fakev4l2.so, failwrite.so) ahead of the ASan runtime;
# this only turns off the runtime's start-up check of the library order.
# Each test writes its reports into its own folder, $logs/TEST/.
set_options() {
    common="halt_on_error=1:log_path=$1/report"
    ASAN_OPTIONS="$common:detect_leaks=1:abort_on_error=0:verify_asan_link_order=0:strict_init_order=1"
    UBSAN_OPTIONS="$common:print_stacktrace=1"
    TSAN_OPTIONS="$common:second_deadlock_stack=1"
    export ASAN_OPTIONS UBSAN_OPTIONS TSAN_OPTIONS
}
# tests/cli/test_caltool.sh links the library into its own programs: with the
# sanitizer runtime (TEST_LDFLAGS), and only with gcc (CALTOOL_CCS), whose
# runtime the library was instrumented for
CC=gcc CALTOOL_CCS=gcc TEST_LDFLAGS="$SAN_LDFLAGS"
B=$b
export CC CALTOOL_CCS TEST_LDFLAGS B

# where REPORT: the FILE:LINE a report names (UBSan: its "runtime error" line;
# ASan, TSan: the SUMMARY line's frame); empty for a leak (no single line)
where() {
    w=$(sed -n 's/^\([^ :]*\):\([0-9]*\):[0-9]*: runtime error:.*/\1:\2/p' "$1" | head -1)
    [ -n "$w" ] || w=$(sed -n 's/^SUMMARY: [A-Za-z]*Sanitizer: [^ ]* \([^ :]*\):\([0-9]*\).*/\1:\2/p' "$1" | head -1)
    printf '%s' "$w"
}

limit=
command -v timeout >/dev/null 2>&1 && limit="timeout ${TEST_TIMEOUT:-900}"
passed=0 failed=0 skipped=0 blocked=0 failed_names= blocked_names= seen_pending=
for t in $tests $SAN_SCRIPTS; do
    n=$(basename "$t")
    dir=$logs/$n
    mkdir -p "$dir"
    set_options "$dir"
    echo "== $n"
    t0=$(date +%s)
    case $t in
    *.sh) $limit sh "$t" ;;
    *) $limit "$t" ;;
    esac
    trc=$?
    secs=$(($(date +%s) - t0))
    unknown=0 pend=
    for r in $(ls "$dir"); do
        w=$(where "$dir/$r")
        case " $SAN_PENDING " in
        *" $w "*) [ -n "$w" ] && pend="$pend $w" ;;
        *) unknown=1 ;;
        esac
    done
    if [ "$unknown" = 1 ]; then
        failed=$((failed + 1)); failed_names="$failed_names $n"
        echo "-- FAIL $n (exit $trc): sanitizer report(s):"
        for r in $(ls "$dir"); do
            w=$(where "$dir/$r")
            case " $SAN_PENDING " in *" $w "*) [ -n "$w" ] && { echo "   ($r: $w, pending)"; continue; } ;; esac
            echo "---- $r"; cat "$dir/$r"
        done
    elif [ -n "$pend" ]; then
        pend=$(printf '%s\n' $pend | sort -u | tr '\n' ' ')
        seen_pending="$seen_pending $pend"
        blocked=$((blocked + 1)); blocked_names="$blocked_names $n"
        echo "-- PENDING $n (exit $trc): stopped by the known report(s) $pend(SAN_PENDING_$name)"
    else
        case $trc in
        0) passed=$((passed + 1)); echo "-- PASS $n (${secs}s)" ;;
        77) skipped=$((skipped + 1)); echo "-- SKIP $n" ;;
        *) failed=$((failed + 1)); failed_names="$failed_names $n"; echo "-- FAIL $n (exit $trc, ${secs}s)" ;;
        esac
    fi
done

echo
rc=0
[ "$failed" -gt 0 ] && { echo "sanitize $name failed:$failed_names"; rc=1; }
if [ "$blocked" -gt 0 ]; then
    echo "sanitize $name: PENDING library fixes stopped:$blocked_names"
    for w in $(printf '%s\n' $seen_pending | sort -u); do
        f=$(grep -rl "^$w:\|^SUMMARY: .* $w[: ]" "$logs" 2>/dev/null | head -1)
        echo "---- $w (first report: $f)"
        [ -n "$f" ] && head -12 "$f"
    done
fi
# an entry no report names any more: the fix landed, the entry must go
for w in $SAN_PENDING; do
    case " $seen_pending " in
    *" $w "*) ;;
    *) echo "sanitize $name: $w is in SAN_PENDING_$name (mk/sanitize.mk) but no report names it: remove it"; rc=1 ;;
    esac
done
now=$(date +%s)
echo "sanitize $name: $passed passed, $failed failed, $skipped skipped, $blocked pending; build $((built - start)) s, run $((now - built)) s: $([ "$rc" = 0 ] && echo passed || echo FAILED)"
exit $rc
