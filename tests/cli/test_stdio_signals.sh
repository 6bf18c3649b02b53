#!/bin/sh
# The tools' standard streams, signals and sidecars (tools/common/outfile.h):
#  - "-" and /dev/stdout into a pipe or /dev/null are written in place and
#    succeed (no fsync on what cannot be synced);
#  - with fd 1 closed at start, "-" is refused instead of landing in
#    whatever file took fd 1;
#  - a fatal signal (HUP, USR1, USR2, ALRM, VTALRM, a second INT) leaves no
#    hidden temporary ".NAME.XXXXXX" and no sidecar of a missing file;
#  - a --z16 write failure (ulimit -f) removes the stream's sidecars with it,
#    and is an error line, not a death by SIGXFSZ.
#   B=build sh tests/cli/test_stdio_signals.sh

B=${B:-build}
. "$(dirname "$0")/../support/built.sh"
need_built "$B" dhpsf dhpsf-calib dhpsf-caltool dhpsf-sim dhpsf-stream tests/fakev4l2.so || exit 77
DHPSF=$(abs "$B/dhpsf")
CALTOOL=$(abs "$B/dhpsf-caltool")
STREAM=$(abs "$B/dhpsf-stream")
FAKE=$(abs "$B/tests/fakev4l2.so")
BD=$(abs "$B/dhpsf")
BD=$(dirname "$BD")

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-stdio.XXXXXX") || exit 1
tmp=$(cd "$tmp" && pwd -P)
trap 'rm -rf "$tmp"' EXIT
trap 'exit 1' INT TERM
. "$(dirname "$0")/../support/shelltest.sh"
cases=0

sim_scene "$BD" "$tmp" 192 128 || exit 1
CAL=$tmp/cal.txt
IMG=$tmp/scene/coded.pgm

# ------------------------------------------------ "-" and /dev/stdout in place
"$CALTOOL" convert "$CAL" "$tmp/ref.bin" 2>"$tmp/err" || { bad "caltool convert to a file"; exit 1; }
"$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/ref.pfm" >/dev/null 2>"$tmp/err" ||
    { bad "dhpsf --depth to a file"; exit 1; }

# stderr holds nothing but dhpsf's summary line (moved there from stdout
# when stdout is an output)
quiet_err() { ! grep -qv 'tiles, .* valid, median z' "$tmp/err"; }

# pipe_case LABEL REF CMD...: CMD's stdout through a pipe must equal REF,
# with exit 0 and no error
pipe_case() {
    label=$1
    ref=$2
    shift 2
    cases=$((cases + 1))
    { "$@" 2>"$tmp/err"; echo $? >"$tmp/rc"; } | cat >"$tmp/piped"
    rc=$(cat "$tmp/rc")
    if [ "$rc" -eq 0 ] && quiet_err && cmp -s "$ref" "$tmp/piped"; then
        ok "$label: exit 0, every byte"
    else
        bad "$label: exit $rc, $(wc -c <"$tmp/piped") of $(wc -c <"$ref") bytes"
    fi
}
pipe_case "caltool convert - into a pipe" "$tmp/ref.bin" "$CALTOOL" convert "$CAL" - --to blob
pipe_case "caltool convert /dev/stdout into a pipe" "$tmp/ref.bin" "$CALTOOL" convert "$CAL" /dev/stdout --to blob
pipe_case "dhpsf --depth - into a pipe" "$tmp/ref.pfm" "$DHPSF" --calib "$CAL" --in "$IMG" --depth -
pipe_case "dhpsf --depth /dev/stdout into a pipe" "$tmp/ref.pfm" \
    "$DHPSF" --calib "$CAL" --in "$IMG" --depth /dev/stdout

cases=$((cases + 1))
if "$CALTOOL" convert "$CAL" - --to blob >/dev/null 2>"$tmp/err" &&
    "$DHPSF" --calib "$CAL" --in "$IMG" --depth - >/dev/null 2>>"$tmp/err" && quiet_err; then
    ok "- onto /dev/null: exit 0"
else
    bad "- onto /dev/null"
fi

# ------------------------------------------------------- fd 1 closed at start
# "-" must not write into whatever file took fd 1
closed_case() {
    label=$1
    shift
    cases=$((cases + 1))
    rm -rf "$tmp/closed"
    mkdir "$tmp/closed"
    (cd "$tmp/closed" && "$@" 1>&- 2>"$tmp/all")
    rc=$?
    grep -v '^dhpsf-stream: /dev/video0: ' "$tmp/all" >"$tmp/err"
    if [ $rc -ge 1 ] && [ $rc -lt 128 ] && [ "$(grep -c '' "$tmp/err")" -eq 1 ] &&
        grep -q 'standard output' "$tmp/err" && grep -q 'closed' "$tmp/err" &&
        [ "$(find "$tmp/closed" -name '.*' -type f | wc -l)" -eq 0 ]; then
        ok "$label: $(cat "$tmp/err")"
    else
        bad "$label: exit $rc"
    fi
}
closed_case "caltool convert - with fd 1 closed" "$CALTOOL" convert "$CAL" - --to blob
closed_case "dhpsf --depth - with fd 1 closed" \
    "$DHPSF" --calib "$CAL" --in "$IMG" --tiles t.csv --depth - --depth-png d.png
closed_case "dhpsf-stream --z16 - with fd 1 closed" \
    env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" "$STREAM" --device /dev/video0 --calib "$CAL" --quiet \
    --frames 2 --z16 -
cases=$((cases + 1))
if (cd "$tmp/closed" && "$CALTOOL" convert "$CAL" x.bin 1>&- 0<&- 2>"$tmp/err") && cmp -s "$tmp/closed/x.bin" "$tmp/ref.bin"; then
    ok "a file output with fds 0 and 1 closed: written"
else
    bad "a file output with fds 0 and 1 closed"
fi

# ------------------------------------------------------------ fatal signals
# nothing hidden, no sidecar of a missing stream, after the signal's death
leftovers() {
    find "$1" -name '.*' -type f >"$tmp/left"
    for s in "$1"/*.json "$1"/*.csv; do
        [ -e "$s" ] || continue
        case $s in
        *.z16.json) [ -e "${s%.json}" ] || echo "$s" >>"$tmp/left" ;;
        *.z16.frames.csv) [ -e "${s%.frames.csv}" ] || echo "$s" >>"$tmp/left" ;;
        esac
    done
    [ ! -s "$tmp/left" ]
}
for sig in HUP USR1 USR2 ALRM VTALRM; do
    cases=$((cases + 1))
    d=$tmp/sig_$sig
    mkdir "$d"
    env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" FAKEV4L2_FPS=25 "$STREAM" --device /dev/video0 --calib "$CAL" \
        --quiet --z16 "$d/s.z16" 2>"$tmp/err" &
    pid=$!
    sleep 1.5
    kill -$sig $pid
    wait $pid
    rc=$?
    if [ $rc -ne 0 ] && leftovers "$d"; then
        ok "SIG$sig mid-stream: exit $rc, no temporary, no orphan sidecar"
    else
        ls -la "$d" >>"$tmp/err"
        bad "SIG$sig mid-stream (exit $rc): left $(tr '\n' ' ' <"$tmp/left")"
    fi
done

# a second Ctrl-C during the stop kills at once; the frames so far stay or go, whole
cases=$((cases + 1))
d=$tmp/sig_INT2
mkdir "$d"
env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" FAKEV4L2_FPS=25 "$STREAM" --device /dev/video0 --calib "$CAL" --quiet --z16 "$d/s.z16" 2>"$tmp/err" &
pid=$!
sleep 1.5
kill -INT $pid
kill -INT $pid
wait $pid
rc=$?
if leftovers "$d"; then
    ok "two SIGINTs: exit $rc, no temporary, no orphan sidecar"
else
    bad "two SIGINTs (exit $rc): left $(tr '\n' ' ' <"$tmp/left")"
fi

# ----------------------------------------------- a --z16 write failure (EFBIG)
# 192x128 frames are 48 KiB: the limit (200 blocks of 512 bytes) lets two through
for trap_xfsz in ignored default; do
    cases=$((cases + 1))
    d=$tmp/fsize_$trap_xfsz
    mkdir "$d"
    (
        ulimit -f 200
        [ $trap_xfsz = ignored ] && trap '' XFSZ
        exec env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" "$STREAM" --device /dev/video0 --calib "$CAL" \
            --quiet --frames 5 --z16 "$d/s.z16" 2>"$tmp/all"
    )
    rc=$?
    grep -v '^dhpsf-stream: /dev/video0: \|frames in' "$tmp/all" >"$tmp/err"
    if [ $rc -eq 1 ] && [ ! -e "$d/s.z16" ] && leftovers "$d" && [ ! -e "$d/s.z16.json" ] &&
        [ ! -e "$d/s.z16.frames.csv" ] && grep -q 'File too large' "$tmp/err"; then
        ok "--z16 over ulimit -f (SIGXFSZ $trap_xfsz): exit 1, $(cat "$tmp/err"), no sidecars left"
    else
        ls -la "$d" >>"$tmp/err"
        bad "--z16 over ulimit -f (SIGXFSZ $trap_xfsz): exit $rc"
    fi
done

echo "$((cases - failed)) of $cases cases passed"
[ $failed -eq 0 ]
