#!/bin/sh
# dhpsf-stream end to end, exactly as a user runs it against a camera, with
# the fake V4L2 device (tests/ports/fakev4l2, LD_PRELOAD) serving a simulated coded
# scene in many pixel formats:
#  - depth (--z16 and --out) equals the dhpsf CLI's on the same image (grey,
#    YUV and RGB formats, 8..16 bits, packed or not, single- and multi-planar,
#    a padded stride, a size the driver adjusts, fewer buffers than asked);
#    Bayer formats agree with `dhpsf --bayer` and with each other;
#  - the depth is checked against the scene's ground truth;
#  - corrupt, short and dropped frames are skipped and counted; EINTR/EAGAIN
#    do not matter; a device lost mid-stream exits 1 with every frame
#    delivered before it written intact;
#  - a missing device, a device without capture, an unsupported format: one
#    line, exit 1; Ctrl-C stops cleanly with exit 0;
#  - the fake's exit check (status 97) proves every run closed the device,
#    unmapped every buffer and stopped streaming, on every exit path.
# Exit 77 (skipped) while the tools are not built.
#   B=build sh tests/ports/test_v4l2_stream.sh

B=${B:-build}
. "$(dirname "$0")/../support/built.sh"
need_built "$B" dhpsf-stream dhpsf dhpsf-sim dhpsf-calib tests/fakev4l2.so tests/z16tool || exit 77
STREAM=$(abs "$B/dhpsf-stream")
DHPSF=$(abs "$B/dhpsf")
SIM=$(abs "$B/dhpsf-sim")
CALIB=$(abs "$B/dhpsf-calib")
FAKE=$(abs "$B/tests/fakev4l2.so")
Z16=$(abs "$B/tests/z16tool")

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-v4l2.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM

failed=0
cases=0
ok() { echo "ok   $1"; }
bad() {
    echo "FAIL $1"
    [ -f "$tmp/err" ] && sed 's/^/     | /' "$tmp/err" | head -20
    failed=$((failed + 1))
}

# ------------------------------------------------------------- the scene
# This test is about capture, not optics: the simulator's fast two-lobe
# PSF model when it has one.
psf=
if "$SIM" --help 2>&1 | grep -q twolobe; then psf="--psf twolobe"; fi
W=384
H=256
# shellcheck disable=SC2086
"$SIM" stack --out "$tmp/stack" $psf >"$tmp/log" 2>&1 &&
    "$CALIB" --stack "$tmp/stack/stack.csv" --out "$tmp/cal.txt" >>"$tmp/log" 2>&1 &&
    "$SIM" scene --out "$tmp/scene" --size ${W}x$H $psf >>"$tmp/log" 2>&1 || {
    cat "$tmp/log"
    echo "FAIL: could not simulate the scene"
    exit 1
}
IMG=$tmp/scene/coded.pgm
CAL=$tmp/cal.txt
"$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/ref.pfm" >/dev/null 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: dhpsf on the coded image"
    exit 1
}
for cfa in RGGB GRBG GBRG BGGR; do
    "$DHPSF" --calib "$CAL" --in "$IMG" --bayer $cfa --depth "$tmp/ref_$cfa.pfm" >/dev/null 2>"$tmp/err" || {
        cat "$tmp/err"
        echo "FAIL: dhpsf --bayer $cfa"
        exit 1
    }
done

# stream NAME [VAR=VALUE...] -- ARGS...: runs dhpsf-stream on the fake device
# with the scene; stdout to $tmp/NAME.out, stderr to $tmp/err; sets $rc.
stream() {
    name=$1
    shift
    envs=
    while [ $# -gt 0 ] && [ "$1" != "--" ]; do
        envs="$envs $1"
        shift
    done
    shift
    cases=$((cases + 1))
    # shellcheck disable=SC2086
    env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" $envs "$STREAM" --device /dev/video0 --calib "$CAL" --quiet "$@" \
        >"$tmp/$name.out" 2>"$tmp/err"
    rc=$?
}

# ------------------------------------------------ formats: same depth as dhpsf
for f in GREY Y10 Y12 Y16 Y10P Y12P YUYV UYVY NV12 NV21 RGB3 BGR3; do
    stream "$f" -- --format $f --frames 3 --z16 "$tmp/$f.z16"
    if [ $rc -eq 0 ] && "$Z16" "$tmp/$f.z16" $W $H --frames 3 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err" &&
        grep -q "$f ${W}x$H" "$tmp/err"; then
        ok "$f: 3 frames, depth identical to dhpsf"
    else
        bad "$f (exit $rc)"
    fi
done

# multi-planar device: NV12 in two buffers, and GREY through the mplane API
for f in NM12 NM21 GREY; do
    stream "mp_$f" FAKEV4L2_MPLANE=1 -- --format $f --frames 2 --z16 "$tmp/mp_$f.z16"
    if [ $rc -eq 0 ] && grep -q "multi-planar" "$tmp/err" &&
        "$Z16" "$tmp/mp_$f.z16" $W $H --frames 2 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err"; then
        ok "multi-planar $f: depth identical to dhpsf"
    else
        bad "multi-planar $f (exit $rc)"
    fi
done

# Bayer: close to dhpsf --bayer (the CLI demosaics to integers, the float
# core gets exact floats); packed and unpacked of one bit depth identical;
# with the float core every bit depth the same on 98% of the samples (the
# fixed-point core's block scaling sees the bit depth).
arith=$("$DHPSF" --version | sed -n 's/.*(\(.*\)).*/\1/p')
for set in "RGGB:RGGB RG10 pRAA RG12 pRCC RG16" "GRBG:GRBG BA10 pgAA BA12 pgCC GR16" \
    "GBRG:GBRG GB10 pGAA GB12 pGCC GB16" "BGGR:BA81 BG10 pBAA BG12 pBCC BYR2"; do
    cfa=${set%%:*}
    first=
    prev=
    for f in ${set#*:}; do
        stream "b_$f" -- --format $f --frames 2 --z16 "$tmp/b_$f.z16"
        if [ $rc -ne 0 ]; then
            bad "Bayer $f (exit $rc)"
            continue
        fi
        # packed: identical to the unpacked before it; another bit depth (float only): near.
        # (RG10 right after RGGB was held identical by accident of prev = first: it was, until
        # the map lost its 3x3 median (issue 18) and 2 of 196608 samples rounded 0.1 mm apart)
        case $f in
        p*) same=$prev exact=1 ;;
        *) same=$([ "$arith" = float ] && echo "$first") exact= ;;
        esac
        if [ -n "$same" ] && [ -n "$exact" ]; then
            if "$Z16" "$tmp/b_$f.z16" $W $H --same "$tmp/b_$same.z16" >/dev/null 2>"$tmp/err"; then
                ok "Bayer $f: depth identical to $same"
            else
                bad "Bayer $f differs from $same"
            fi
        elif [ -n "$same" ]; then
            # another bit depth of the same mosaic: the float core's log power
            # is not exactly shift-invariant under ×2^k (its rounding differs
            # bin by bin), so a tile on a validity threshold may flip: nearly
            # every sample the same, within 0.1 mm
            if "$Z16" "$tmp/b_$f.z16" $W $H --same "$tmp/b_$same.z16" --same-share 0.98 0.1 >"$tmp/near.txt" 2>"$tmp/err"; then
                ok "Bayer $f: depth as $same's ($(tail -1 "$tmp/near.txt"))"
            else
                cat "$tmp/near.txt" >>"$tmp/err"
                bad "Bayer $f differs from $same"
            fi
        elif "$Z16" "$tmp/b_$f.z16" $W $H --frames 2 --close "$tmp/ref_$cfa.pfm" 0.5 0.9 >/dev/null 2>"$tmp/err"; then
            ok "Bayer $f: within 0.5 mm of dhpsf --bayer $cfa on >= 90% of pixels"
        else
            bad "Bayer $f against dhpsf --bayer $cfa"
        fi
        [ -z "$first" ] && first=$f
        prev=$f
    done
done

# ---------------------------------------- a driver that adjusts and pads
stream adjust FAKEV4L2_PAD=3 FAKEV4L2_ALIGN=1 FAKEV4L2_BUFFERS=2 -- --size 1000x1000 --buffers 6 --format Y16 \
    --frames 4 --z16 "$tmp/adjust.z16"
if [ $rc -eq 0 ] && grep -q "Y16 ${W}x$H, stride $((2 * W + 3)), 2 buffers (size adjusted by the driver)" "$tmp/err" &&
    grep -q "converted" "$tmp/err" &&
    "$Z16" "$tmp/adjust.z16" $W $H --frames 4 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err"; then
    ok "size and odd stride from the driver, 2 buffers granted: depth identical"
else
    bad "driver-adjusted size/stride (exit $rc)"
fi

# --------------------------------------------- outputs against the truth
stream out FAKEV4L2_FPS=200 -- --frames 2 --out "$tmp/out" --z16 "$tmp/out.z16" --format GREY
if [ $rc -eq 0 ] && [ -s "$tmp/out/frame_000000.depth.png" ] && [ -s "$tmp/out/frame_000001.depth.png" ] &&
    "$Z16" "$tmp/out.z16" $W $H --frames 2 --equal "$tmp/out/frame_000001.depth.pfm" >/dev/null 2>>"$tmp/err"; then
    ok "--out: a PFM and a PNG per frame, the same depth as --z16"
else
    bad "--out (exit $rc)"
fi
cases=$((cases + 1))
"$SIM" compare --truth "$tmp/scene/truth_depth.pfm" --depth "$tmp/out/frame_000000.depth.pfm" >"$tmp/cmp" 2>"$tmp/err"
"$SIM" compare --truth "$tmp/scene/truth_depth.pfm" --depth "$tmp/ref.pfm" >"$tmp/cmp_ref" 2>>"$tmp/err"
valid=$(awk '$1 == "valid" { print $2 }' "$tmp/cmp")
w2=$(awk '$1 == "within_2mm" { print $2 }' "$tmp/cmp")
w2ref=$(awk '$1 == "within_2mm" { print $2 }' "$tmp/cmp_ref")
# Bounds a little below what the simulated scene gives (about 85 % valid,
# 86 % within 2 mm with the two-lobe model), and never below the CLI.
if [ -n "$valid" ] && awk -v v="$valid" -v w="$w2" -v r="$w2ref" 'BEGIN { exit !(v >= 60 && w >= 70 && w >= r) }'; then
    ok "depth against the truth: $valid % valid, $w2 % of them within 2 mm"
else
    cat "$tmp/cmp" >>"$tmp/err"
    bad "depth against the truth (valid $valid %, within 2 mm $w2 %, CLI $w2ref %)"
fi
# the z16 codes decode to the depth (0.1 mm steps)
cases=$((cases + 1))
if "$Z16" "$tmp/out.z16" $W $H --pfm 0 "$tmp/z16.pfm" >/dev/null 2>"$tmp/err" &&
    "$SIM" compare --truth "$tmp/scene/truth_depth.pfm" --depth "$tmp/z16.pfm" >"$tmp/cmp16" 2>>"$tmp/err" &&
    [ "$(awk '$1 == "valid" { print $2 }' "$tmp/cmp16")" = "$valid" ]; then
    ok "z16 decodes to the same valid pixels"
else
    bad "z16 decoding"
fi

# ------------------------------------------ skipped frames and retries
stream faults FAKEV4L2_FAULTS=dqbuf:2=error,dqbuf:3=short,dqbuf:5=zero,dqbuf:7=drop,poll:1=EINTR,dqbuf:4=EAGAIN,poll:6=EAGAIN,qbuf:5=EINTR -- \
    --frames 4 --z16 "$tmp/faults.z16"
if [ $rc -eq 0 ] && grep -q "4 frames in" "$tmp/err" && grep -q "skipped 3 (1 corrupt, 2 short), dropped 1" "$tmp/err" &&
    "$Z16" "$tmp/faults.z16" $W $H --frames 4 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err"; then
    ok "corrupt, short and dropped frames skipped and counted; EINTR/EAGAIN retried"
else
    bad "skipped frames (exit $rc)"
fi

# ------------------------------------------------ device lost mid-stream
for e in ENODEV EIO; do
    stream "lost_$e" FAKEV4L2_FAULTS=dqbuf:4=$e -- --frames 10 --z16 "$tmp/lost_$e.z16" --out "$tmp/lost_$e"
    n=$(ls "$tmp/lost_$e" 2>/dev/null | grep -c 'depth.pfm$')
    if [ $rc -eq 1 ] && grep -q "device lost" "$tmp/err" && grep -q "after 3 frames" "$tmp/err" && [ "$n" = 3 ] &&
        "$Z16" "$tmp/lost_$e.z16" $W $H --frames 3 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err"; then
        ok "$e mid-stream: exit 1, 'device lost', the 3 frames before it intact"
    else
        bad "$e mid-stream (exit $rc, $n frames written)"
    fi
done

# ------------------------------------------------ one clear line, exit 1
# fail NAME STATUS PATTERN [VAR=VALUE...] -- ARGS...
fail() {
    fname=$1
    want=$2
    pat=$3
    shift 3
    stream "$fname" "$@"
    lines=$(wc -l <"$tmp/err" | tr -d ' ')
    if [ $rc -eq "$want" ] && [ "$lines" = 1 ] && grep -q "^dhpsf-stream: .*$pat" "$tmp/err"; then
        ok "$fname: exit $want, '$(cat "$tmp/err")'"
    else
        bad "$fname (exit $rc, $lines lines on stderr)"
    fi
}
fail missing-device 1 "/dev/dhpsf-no-such-video: cannot open: No such file or directory" -- --device /dev/dhpsf-no-such-video
fail no-capture 1 "not a video capture device" FAKEV4L2_NO_CAPTURE=1 --
fail no-streaming 1 "no streaming I/O" FAKEV4L2_NO_STREAMING=1 --
fail unsupported-device 1 "no pixel format dhpsf can use (device offers: MJPG H264" FAKEV4L2_FORMATS=MJPG,H264 --
fail format-not-offered 1 "does not capture GREY (it offers: YUYV)" FAKEV4L2_FORMATS=YUYV -- --format GREY
fail format-unknown 2 "'MJPG' is not a pixel format dhpsf converts" -- --format MJPG
fail not-v4l2 1 "/dev/null: not a V4L2 device" -- --device /dev/null
fail busy 1 "cannot open: Device or resource busy" FAKEV4L2_FAULTS=open:1=EBUSY --
fail no-calib 1 "nosuch.txt" -- --calib "$tmp/nosuch.txt"
fail usage 2 "--device /dev/videoN is required" -- --device=

# errors after the device is up: the info line, then one error line
late() {
    lname=$1
    pat=$2
    shift 2
    stream "$lname" "$@"
    if [ $rc -eq 1 ] && [ "$(wc -l <"$tmp/err" | tr -d ' ')" = 2 ] && grep -q "$pat" "$tmp/err"; then
        ok "$lname: exit 1, '$(tail -n 1 "$tmp/err")'"
    else
        bad "$lname (exit $rc)"
    fi
}
late too-small "smaller than the 128x128 tile" -- --size 96x64
late timeout "no frame within 200 ms after 0 frames" FAKEV4L2_FAULTS=dqbuf:1+=error -- --timeout 200
late streamon "VIDIOC_STREAMON" FAKEV4L2_FAULTS=streamon:1=EINVAL --

# ------------------------------------------------------ stdout and Ctrl-C
cases=$((cases + 1))
env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" "$STREAM" --device /dev/video0 --calib "$CAL" --quiet --frames 2 \
    --z16 - 2>"$tmp/err" >"$tmp/stdout.z16"
rc=$?
if [ $rc -eq 0 ] && "$Z16" "$tmp/stdout.z16" $W $H --frames 2 --equal "$tmp/ref.pfm" >/dev/null 2>>"$tmp/err"; then
    ok "--z16 - writes the stream to stdout"
else
    bad "--z16 - (exit $rc)"
fi

cases=$((cases + 1))
env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" FAKEV4L2_FPS=25 "$STREAM" --device /dev/video0 --calib "$CAL" \
    --z16 "$tmp/sigint.z16" 2>"$tmp/err" &
pid=$!
sleep 2
kill -INT $pid
wait $pid
rc=$?
n=$("$Z16" "$tmp/sigint.z16" $W $H 2>>"$tmp/err" | awk '{ print $2 }')
if [ $rc -eq 0 ] && [ "${n:-0}" -ge 5 ] && grep -q "fps, latency" "$tmp/err" && grep -q "^dhpsf-stream: $n frames in" "$tmp/err"; then
    ok "Ctrl-C: exit 0 after $n whole frames, per-second statistics and a summary"
else
    bad "Ctrl-C (exit $rc, ${n:-0} frames)"
fi

echo
echo "$((cases - failed)) of $cases cases passed"
[ $failed -eq 0 ]
