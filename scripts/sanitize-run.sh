#!/bin/sh
# One set of make check-sanitize (mk/sanitize.mk): builds the library, the
# given unit tests and targets with sanitizer flags in SAN_B through the top
# Makefile, runs the unit tests and the shell tests with tests/run.sh, and
# fails if any test fails or any sanitizer wrote a report.
# Environment (set by mk/sanitize.mk): SAN_NAME, SAN_B, SAN_FIXED, SAN_CFLAGS,
# SAN_LDFLAGS, SAN_UNIT (test names), SAN_SCRIPTS (tests/*/test_*.sh),
# SAN_TARGETS (more make targets; @B@ stands for SAN_B), MAKE, KISSFFT_DIR.
# Reports go to SAN_B/reports/report.PID (log_path) and are printed at the end:
# a report in a program a test expects to fail still fails the set.
set -u
name=$SAN_NAME
b=$SAN_B
make=${MAKE:-make}
start=$(date +%s)
mkdir -p "$b"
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
common="halt_on_error=1:log_path=$logs/report"
ASAN_OPTIONS="$common:detect_leaks=1:abort_on_error=0:verify_asan_link_order=0:strict_init_order=1"
UBSAN_OPTIONS="$common:print_stacktrace=1"
TSAN_OPTIONS="$common:second_deadlock_stack=1"
export ASAN_OPTIONS UBSAN_OPTIONS TSAN_OPTIONS
# tests/cli/test_caltool.sh links the library into its own programs: with the
# sanitizer runtime (TEST_LDFLAGS), and only with gcc (CALTOOL_CCS), whose
# runtime the library was instrumented for
CC=gcc CALTOOL_CCS=gcc TEST_LDFLAGS="$SAN_LDFLAGS"
export CC CALTOOL_CCS TEST_LDFLAGS

# shellcheck disable=SC2086
RUN_SCRIPTS=0 B="$b" sh tests/run.sh $tests $SAN_SCRIPTS
rc=$?

reports=$(ls "$logs" 2>/dev/null)
if [ -n "$reports" ]; then
    echo
    echo "sanitize $name: $(echo "$reports" | wc -l) sanitizer report(s):"
    for r in $reports; do
        echo "---- $r"
        cat "$logs/$r"
    done
    rc=1
fi
now=$(date +%s)
echo "sanitize $name: build $((built - start)) s, run $((now - built)) s: $([ "$rc" = 0 ] && echo passed || echo FAILED)"
exit $rc
