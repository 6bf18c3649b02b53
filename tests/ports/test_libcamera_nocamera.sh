#!/bin/sh
# The libcamera port on a machine without a camera (CI: libcamera's
# CameraManager starts and lists none). Whoever asks for a camera gets one
# clear line saying there is none and a non-zero exit:
#  - a C program on the backend (build/tests/libcamera_probe): first camera,
#    a camera by id; listing says nothing and succeeds;
#  - dhpsf-stream --libcamera [--camera ID], exactly as a user runs it, with
#    libcamera's own log lines kept out of the way (exactly one line);
#  - under valgrind when it is installed: no invalid access, nothing lost
#    (the manager is started, asked and stopped on that path).
# Exit 77 (skipped) when the port is not built, or when a camera IS
# attached (tests/ports/test_libcamera_stream.sh is then the one that runs).
#   B=build sh tests/ports/test_libcamera_nocamera.sh

here=$(cd "$(dirname "$0")" && pwd)
. "$here/libcamera_common.sh"

LIBCAMERA_LOG_LEVELS='*:ERROR' "$PROBE" --list >"$tmp/ids" 2>"$tmp/err" || {
    bad "libcamera_probe --list (the camera manager does not start)"
    exit 1
}
if [ -s "$tmp/ids" ]; then
    echo "SKIP: a libcamera camera is attached ($(tr '\n' ' ' <"$tmp/ids")); this test needs none," \
        "tests/ports/test_libcamera_stream.sh streams from it"
    exit 77
fi
ok "libcamera lists no camera, and listing succeeds"

# expect_no_camera NAME CMD...: non-zero exit, and exactly one stderr line
# (libcamera's log kept to errors) that says "no camera found".
expect_no_camera() {
    name=$1
    shift
    "$@" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    lines=$(wc -l <"$tmp/err")
    if [ "$rc" -eq 0 ]; then
        bad "$name: exit 0 without a camera"
    elif [ "$rc" -ge 128 ]; then
        bad "$name: killed by signal $((rc - 128))"
    elif ! grep -q "no camera found" "$tmp/err"; then
        bad "$name: no 'no camera found' message"
    elif [ "$lines" -ne 1 ]; then
        bad "$name: $lines lines on stderr, want 1"
    else
        ok "$name: exit $rc, '$(cat "$tmp/err")'"
    fi
}

export LIBCAMERA_LOG_LEVELS='*:ERROR'
expect_no_camera "backend, first camera" "$PROBE"
expect_no_camera "backend, --camera by id" "$PROBE" --camera /base/soc/i2c0mux/i2c@1/imx219@10
expect_no_camera "backend, --camera by index" "$PROBE" --camera 0 --format pRAA --size 640x480

if [ -x "$STREAM" ] && "$STREAM" --help 2>&1 | grep -q -- --libcamera; then
    expect_no_camera "dhpsf-stream --libcamera" "$STREAM" --libcamera --calib "$CAL" --frames 3
    expect_no_camera "dhpsf-stream --camera ID" "$STREAM" --camera 0 --calib "$CAL"
    # the tool keeps libcamera's INFO/WARN lines out by itself
    (unset LIBCAMERA_LOG_LEVELS && exec "$STREAM" --libcamera --calib "$CAL") >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -eq 1 ] && [ "$(wc -l <"$tmp/err")" -eq 1 ] && grep -q "^dhpsf-stream: .*no camera found" "$tmp/err"; then
        ok "dhpsf-stream --libcamera without LIBCAMERA_LOG_LEVELS: exit 1, one line"
    else
        bad "dhpsf-stream --libcamera without LIBCAMERA_LOG_LEVELS: exit $rc"
    fi
    # usage errors stay usage errors
    "$STREAM" --libcamera --device /dev/video0 --calib "$CAL" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -eq 2 ]; then ok "--libcamera with --device: usage error (exit 2)"; else bad "--libcamera with --device: exit $rc"; fi
elif [ -x "$STREAM" ]; then
    echo "note $STREAM has no --libcamera yet (the tool's patch is not applied): the backend alone was checked"
else
    echo "note $STREAM not built: the backend alone was checked"
fi

valgrind_probe "the no-camera path" "no camera found"
finish
