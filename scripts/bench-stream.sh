#!/bin/sh
# make bench-stream (and make bench): dhpsf-stream through the fake V4L2
# device (tests/ports/fakev4l2) at 640x480 and 1280x720, one "name value unit" per
# line: frames per second and per-frame processing for a format the core
# reads in place (GREY) and one it converts (MIPI-packed 10-bit Bayer), the
# time of processing alone (dhpsf on the same image), the ratio of a
# streamed frame's wall time to it, and the capture path and the conversion
# on their own (dhpsf-stream --capture-only). The fake delivers frames as
# fast as they are asked for, so fps is the pipeline's own limit.
# Needs B (build dir) with dhpsf-stream, dhpsf, dhpsf-sim, dhpsf-calib and
# tests/fakev4l2.so. BENCH_FRAMES (default 30) frames per run.
set -e

B=${B:-build}
FRAMES=${BENCH_FRAMES:-30}
for t in dhpsf-stream dhpsf dhpsf-sim dhpsf-calib tests/fakev4l2.so; do
    [ -e "$B/$t" ] || {
        echo "bench-stream: missing $B/$t (make tools $B/tests/fakev4l2.so)" >&2
        exit 1
    }
done
abs() { (cd "$(dirname "$1")" && echo "$(pwd)/$(basename "$1")"); }
FAKE=$(abs "$B/tests/fakev4l2.so")
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-bench-stream.XXXXXX")
trap 'rm -rf "$tmp"' EXIT INT TERM

# The optics do not change the cost per frame: the fast PSF model when there is one.
psf=
if "$B/dhpsf-sim" --help 2>&1 | grep -q twolobe; then psf="--psf twolobe"; fi
# shellcheck disable=SC2086
"$B/dhpsf-sim" stack --out "$tmp/stack" $psf >/dev/null 2>&1
"$B/dhpsf-calib" --stack "$tmp/stack/stack.csv" --out "$tmp/cal.txt" >/dev/null 2>&1

# field NAME FILE: the number after "NAME " in the summary line
field() {
    sed -n "s/.*$1 \([0-9.]*\).*/\1/p" "$2" | tail -n 1
}

echo "# stream: dhpsf-stream through the fake V4L2 device ($FRAMES frames per run)"
for size in 640x480 1280x720; do
    # shellcheck disable=SC2086
    "$B/dhpsf-sim" scene --out "$tmp/$size" --size "$size" $psf >/dev/null 2>&1
    img=$tmp/$size/coded.pgm
    "$B/dhpsf" --calib "$tmp/cal.txt" --in "$img" --depth "$tmp/d.pfm" -v >/dev/null 2>"$tmp/cli"
    alone=$(sed -n 's/.*process \([0-9.]*\) ms.*/\1/p' "$tmp/cli")
    echo "process_only_${size}_ms $alone ms"
    for f in GREY pRAA; do
        name=$([ $f = GREY ] && echo grey || echo bayer10p)
        env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$img" "$B/dhpsf-stream" --device /dev/video0 --calib "$tmp/cal.txt" \
            --format $f --frames "$FRAMES" --quiet 2>"$tmp/run"
        fps=$(sed -n 's/.*(\([0-9.]*\) fps).*/\1/p' "$tmp/run")
        proc=$(field "processing mean" "$tmp/run")
        lat=$(field "latency mean" "$tmp/run")
        echo "stream_${size}_${name}_fps $fps fps"
        echo "stream_${size}_${name}_processing_ms $proc ms"
        echo "stream_${size}_${name}_latency_ms $lat ms"
        # wall time per frame over processing alone: capture, conversion and bookkeeping
        awk -v f="$fps" -v a="$alone" -v n="stream_${size}_${name}_over_process_only" \
            'BEGIN { if (f > 0 && a > 0) printf "%s %.3f ratio\n", n, 1000 / f / a }'
        # the capture path alone (the fake's rendering of the frame included)
        # and the conversion alone (what --capture-only times as processing)
        env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$img" "$B/dhpsf-stream" --device /dev/video0 --calib "$tmp/cal.txt" \
            --format $f --frames "$FRAMES" --quiet --capture-only 2>"$tmp/run"
        echo "capture_only_${size}_${name}_fps $(sed -n 's/.*(\([0-9.]*\) fps).*/\1/p' "$tmp/run") fps"
        echo "convert_${size}_${name}_ms $(field "processing mean" "$tmp/run") ms"
    done
done
