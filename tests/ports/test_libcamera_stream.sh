#!/bin/sh
# Streaming from a real libcamera camera (a Raspberry Pi sensor, a UVC
# webcam, vimc ...). Needs one attached: skipped (exit 77) otherwise.
#  - the backend from C captures frames and closes cleanly, by default and
#    by the camera's id;
#  - dhpsf-stream --libcamera writes one --z16 depth frame per captured
#    frame, of the size it reports, and exits 0; the same through --camera;
#  - an unknown camera id and a format the camera lacks fail in one line.
# The calibration is the committed example: the depth is not meaningful
# here (no double-helix optics), the capture path is what is tested.
#   B=build sh tests/ports/test_libcamera_stream.sh
# LIBCAMERA_TEST_CAMERA=ID picks a camera (default: the first listed).

here=$(cd "$(dirname "$0")" && pwd)
. "$here/libcamera_common.sh"
export LIBCAMERA_LOG_LEVELS=${LIBCAMERA_LOG_LEVELS:-*:ERROR}

"$PROBE" --list >"$tmp/ids" 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: libcamera_probe --list"
    exit 1
}
if [ ! -s "$tmp/ids" ]; then
    echo "SKIP: no libcamera camera attached (libcamera lists none); this test needs a real camera" \
        "(tests/ports/test_libcamera_nocamera.sh covers this machine)"
    exit 77
fi
ID=${LIBCAMERA_TEST_CAMERA:-$(head -n 1 "$tmp/ids")}
echo "camera: $ID"


if "$PROBE" --camera "$ID" --frames 10 >"$tmp/out" 2>"$tmp/err" && [ "$(grep -c '^frame ' "$tmp/out")" -eq 10 ]; then
    ok "backend: 10 frames from $ID ($(grep '^format\|^size' "$tmp/out" | tr '\n' ' '))"
else
    bad "backend: 10 frames from $ID"
fi
if "$PROBE" --frames 3 >"$tmp/out" 2>"$tmp/err"; then ok "backend: the first camera"; else bad "backend: the first camera"; fi
"$PROBE" --camera "no-such-camera" >"$tmp/out" 2>"$tmp/err"
rc=$?
if [ "$rc" -eq 1 ] && grep -q "camera 'no-such-camera' not found" "$tmp/err"; then
    ok "unknown camera id: exit 1, '$(cat "$tmp/err")'"
else
    bad "unknown camera id: exit $rc"
fi

if [ -x "$STREAM" ] && "$STREAM" --help 2>&1 | grep -q -- --libcamera; then
    for how in "--libcamera" "--camera $ID"; do
        # shellcheck disable=SC2086
        "$STREAM" $how --calib "$CAL" --frames 5 --tile 64 --quiet --z16 "$tmp/z16" >"$tmp/out" 2>"$tmp/err"
        rc=$?
        size=$(sed -n 's/.* \([0-9][0-9]*\)x\([0-9][0-9]*\), stride.*/\1 \2/p' "$tmp/err" | head -n 1)
        w=${size% *}
        h=${size#* }
        bytes=$(wc -c <"$tmp/z16" 2>/dev/null || echo 0)
        if [ "$rc" -eq 0 ] && [ -n "$size" ] && [ "$bytes" -eq $((5 * w * h * 2)) ]; then
            ok "dhpsf-stream $how: 5 depth frames of ${w}x$h"
        else
            bad "dhpsf-stream $how: exit $rc, $bytes bytes of z16 (size '$size')"
        fi
    done
    "$STREAM" --camera "$ID" --format Y16 --calib "$CAL" --frames 1 >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ "$rc" -eq 0 ]; then
        ok "--format Y16: the camera has it"
    elif [ "$rc" -eq 1 ] && [ "$(ours "$tmp/err" | wc -l)" -eq 1 ] && grep -q "does not capture Y16" "$tmp/err"; then
        ok "--format Y16 the camera lacks: exit 1, one line"
    else
        bad "--format Y16: exit $rc"
    fi
else
    echo "note $STREAM has no --libcamera (the tool's patch is not applied): the backend alone was checked"
fi

finish
