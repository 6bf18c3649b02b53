#!/bin/sh
# ports/ depends one way, down: the dispatcher (ports/capture/capture.c) calls the
# back-ends (ports/capture/v4l2/, ports/capture/libcamera/), the back-ends call the layer
# below them (ports/capture/capture_handle.c) and the core, never up. Checked on
# the built objects: no object references a symbol that a layer above it
# defines. The libcamera objects are checked when the port is built.
#   B=build sh tests/ports/test_layers.sh

B=${B:-build}
P=$B/ports/capture
for o in "$P/capture.o" "$P/capture_handle.o" "$P/v4l2/v4l2.o"; do
    [ -f "$o" ] || {
        echo "SKIP: $o not built (make $B/libdhpsf_capture.a)"
        exit 77
    }
done
command -v nm >/dev/null 2>&1 || {
    echo "FAIL: nm not found (binutils; sh scripts/deps.sh binutils)"
    exit 1
}

backends="$P/v4l2/v4l2.o"
for o in "$P/libcamera/lc_core.o" "$P/libcamera/libcamera_backend.o"; do
    [ -f "$o" ] && backends="$backends $o"
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-layers.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
defined() { nm -g --defined-only "$@" | awk 'NF >= 3 {print $3}' | sort -u; }
undefined() { nm -u "$@" | awk '{print $NF}' | sort -u; }

failed=0
# check NAME LOWER_OBJECTS -- UPPER_OBJECTS: LOWER must use nothing UPPER defines
check() {
    name=$1
    shift
    lower=
    while [ "$1" != -- ]; do
        lower="$lower $1"
        shift
    done
    shift
    # shellcheck disable=SC2086 # word lists of object files
    undefined $lower >"$tmp/u"
    defined "$@" >"$tmp/d"
    up=$(comm -12 "$tmp/u" "$tmp/d" | tr '\n' ' ')
    if [ -n "$up" ]; then
        echo "FAIL $name: calls up into $*: $up"
        failed=$((failed + 1))
    elif [ ! -s "$tmp/d" ]; then
        echo "FAIL $name: $* define nothing (the check checks nothing)"
        failed=$((failed + 1))
    else
        echo "ok   $name: $(wc -l <"$tmp/u") external references, none into $(echo "$@" | sed "s|$P/||g")"
    fi
}

# shellcheck disable=SC2086
check "back-ends below the dispatcher" $backends -- "$P/capture.o"
# shellcheck disable=SC2086
check "capture_handle below the back-ends" "$P/capture_handle.o" -- "$P/capture.o" $backends
# the back-ends do use the layer below (else the split is not what the files say)
# shellcheck disable=SC2086
if undefined $backends | grep -qx dhpsf_capture_default_formats; then
    echo "ok   the back-ends take the default formats from capture_handle.o"
else
    echo "FAIL the back-ends no longer reference dhpsf_capture_default_formats (update this test)"
    failed=$((failed + 1))
fi
[ "$failed" -eq 0 ]
