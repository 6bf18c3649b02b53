#!/bin/sh
# The libcamera port against libcamera's virtual pipeline handler (the
# test-pattern cameras of libcamera 0.4 and later, listed when the build
# installs a virtual.yaml: scripts/libcamera-build.sh does). Unlike the
# no-camera test, this reaches past "no camera found" on a real libcamera:
# camera pick, acquire, generateConfiguration, validate, configure.
#  - without /dev/udmabuf and /dev/dma_heap (this project's machines) the
#    handler cannot allocate frame buffers: opening a virtual camera must
#    fail at the allocation in one line, exit 1, valgrind-clean;
#  - with one of them: frames stream from the virtual camera through the
#    backend and dhpsf-stream (tests/ports/test_libcamera_stream.sh with the
#    virtual cameras only).
# Exit 77 (skipped): the port not built, a libcamera without the virtual
# handler (Debian's 0.0.3) or without its cameras configured.
#   B=build sh tests/ports/test_libcamera_virtual.sh

here=$(cd "$(dirname "$0")" && pwd)
. "$here/libcamera_common.sh"

# The virtual cameras only, whatever else the machine has.
export LIBCAMERA_PIPELINES_MATCH_LIST=virtual
export LIBCAMERA_LOG_LEVELS='*:ERROR'
"$PROBE" --list >"$tmp/ids" 2>"$tmp/err" || {
    sed 's/^/     | /' "$tmp/err"
    echo "FAIL libcamera_probe --list"
    exit 1
}
if [ ! -s "$tmp/ids" ]; then
    echo "SKIP: this libcamera lists no virtual camera (the virtual pipeline handler is in libcamera 0.4+," \
        "and needs share/libcamera/pipeline/virtual/virtual.yaml: scripts/libcamera-build.sh installs one)"
    exit 77
fi
ID=$(head -n 1 "$tmp/ids")
echo "ok   virtual cameras: $(tr '\n' ' ' <"$tmp/ids")"

heap=
for d in /dev/udmabuf /dev/dma_heap; do
    [ -e "$d" ] && heap="$heap $d"
done
if [ -n "$heap" ]; then
    echo "note frame buffers from$heap: streaming from $ID"
    LIBCAMERA_TEST_CAMERA=$ID exec sh "$here/test_libcamera_stream.sh"
fi

# Our line is the last; libcamera may log its own ERROR lines before it
# (the virtual handler has no raw stream and says so when asked for one).
# expect_nobufs NAME CMD...
expect_nobufs() {
    name=$1
    shift
    "$@" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    last=$(tail -n 1 "$tmp/err")
    if [ "$rc" -eq 1 ] && printf '%s\n' "$last" | grep -q "$ID: cannot allocate buffers"; then
        ok "$name: exit 1, '$last'"
    else
        bad "$name: exit $rc, want 1 and '$ID: cannot allocate buffers' last"
    fi
}
echo "note no /dev/udmabuf or /dev/dma_heap: libcamera cannot allocate frame buffers here," \
    "so the open must get through configure() and fail at the allocation"
expect_nobufs "backend, $ID (configure, then no buffers)" "$PROBE" --camera "$ID"
if [ -x "$STREAM" ]; then
    expect_nobufs "dhpsf-stream --camera $ID" "$STREAM" --camera "$ID" --calib "$CAL" --frames 1
    # a format the virtual camera lacks is refused before any buffer
    "$STREAM" --camera "$ID" --format Y16 --calib "$CAL" --frames 1 >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -eq 1 ] && tail -n 1 "$tmp/err" | grep -q "does not capture Y16"; then
        ok "--format Y16 (not offered): exit 1, '$(tail -n 1 "$tmp/err")'"
    else
        bad "--format Y16 (not offered): exit $rc"
    fi
fi
valgrind_probe "open, configure and the failed allocation" "cannot allocate buffers" --camera "$ID"
finish
