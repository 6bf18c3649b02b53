# Shared by tests/ports/test_libcamera_*.sh (sourced, after `here` is set):
# the programs under test, the skip when the port is not built, a temporary
# folder, ok/bad/finish, and the valgrind run of the probe.
B=${B:-build}
PROBE=$B/tests/libcamera_probe
STREAM=$B/dhpsf-stream
CAL=$here/../data/good.cal
if [ "${DHPSF_LIBCAMERA_PORT:-}" = 0 ] || [ ! -x "$PROBE" ]; then
    echo "SKIP: libcamera port not built ('pkg-config libcamera' finds nothing; sh scripts/deps.sh libcamera-dev)"
    exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-lc.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM

failed=0
ok() { echo "ok   $1"; }
bad() {
    echo "FAIL $1"
    [ -f "$tmp/err" ] && sed 's/^/     | /' "$tmp/err" | head -20
    failed=$((failed + 1))
}
finish() {
    [ "$failed" -eq 0 ] || {
        echo "$failed failed"
        exit 1
    }
    exit 0
}

# stderr without libcamera's own log lines ("[0:12:34.567] [pid] ERROR ..."),
# which a camera's pipeline handler may add at the error level
ours() { grep -v '^\[[0-9]*:[0-9][0-9]:[0-9.]*\] \[[0-9]*\] ' "$1"; }

# valgrind_probe NAME PATTERN ARGS...: the probe under valgrind exits 1 with
# PATTERN on stderr, no invalid access, nothing lost (skipped without valgrind)
valgrind_probe() {
    vname=$1
    vpat=$2
    shift 2
    command -v valgrind >/dev/null 2>&1 || {
        echo "note valgrind not installed: $vname not checked"
        return 0
    }
    valgrind -q --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite,indirect \
        "$PROBE" "$@" >"$tmp/out" 2>"$tmp/err"
    vrc=$?
    if [ "$vrc" -eq 1 ] && grep -q "$vpat" "$tmp/err"; then
        ok "valgrind: $vname is clean"
    else
        bad "valgrind on $vname: exit $vrc"
    fi
}
