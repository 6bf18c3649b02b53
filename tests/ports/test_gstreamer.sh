#!/bin/sh
# The GStreamer element dhpsfdepth as a user runs it: gst-inspect-1.0 and
# gst-launch-1.0 pipelines on the plugin in $B (GST_PLUGIN_PATH), plus the
# GstHarness unit tests ($B/tests/test_gstreamer):
#  - gst-inspect lists the element's pads and properties;
#  - filesrc ! pngdec ! videoconvert ! dhpsfdepth ! filesink writes GRAY16_LE
#    depth byte for byte equal to dhpsf-stream --z16 on the same frame (served
#    by the fake V4L2 device), with and without the image and conf pads linked;
#    the image pad's restored frame equals the dhpsf CLI's --restored;
#  - the documented 16-bit PNG branch (depth-unit=1mm, GRAY16_BE, pngenc):
#    each PNG holds the depth pad's samples, --z16 / 10 within a rounding;
#  - v4l2src on the fake V4L2 device (grey, 16-bit, Bayer): depth equal to
#    dhpsf-stream --z16 on the same device;
#  - videotestsrc in GRAY8, GRAY16_LE and RGB at an odd width (padded
#    strides): every frame comes out on every linked pad, in the right size;
#  - no calibration, a bad one, a frame smaller than a tile: the pipeline
#    ends with exit != 0 and an error naming the cause.
# Exit 77 only when the plugin is not built (make gst installs and builds it).
#   B=build sh tests/ports/test_gstreamer.sh

B=${B:-build}
if [ ! -f "$B/libgstdhpsf.so" ] || [ ! -x "$B/tests/test_gstreamer" ]; then
    echo "SKIP: $B/libgstdhpsf.so or $B/tests/test_gstreamer not built (make gst)"
    exit 77
fi
for t in dhpsf dhpsf-stream dhpsf-sim dhpsf-calib tests/fakev4l2.so; do
    if [ ! -e "$B/$t" ]; then
        echo "SKIP: $B/$t not built"
        exit 77
    fi
done
abs() { (cd "$(dirname "$1")" && echo "$(pwd)/$(basename "$1")"); }
BD=$(abs "$B/libgstdhpsf.so")
BD=$(dirname "$BD")
DHPSF=$BD/dhpsf
STREAM=$BD/dhpsf-stream
FAKE=$BD/tests/fakev4l2.so
PY=/usr/bin/python3
export GST_PLUGIN_PATH="$BD"
# a registry of our own: never the user's, never stale
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-gst.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
export GST_REGISTRY="$tmp/registry.bin"

. "$(dirname "$0")/../support/shelltest.sh"
# LAUNCH_TIMEOUT (s, default 120) and LAUNCH_VMEM (KiB, ulimit -v; none by
# default) bound a run that must fail fast
launch() {
    (
        [ -n "${LAUNCH_VMEM:-}" ] && ulimit -v "$LAUNCH_VMEM"
        exec timeout "${LAUNCH_TIMEOUT:-120}" gst-launch-1.0 -q "$@"
    ) >"$tmp/out" 2>"$tmp/err"
}

# ------------------------------------------------------------ unit tests
if "$BD/tests/test_gstreamer" >"$tmp/err" 2>&1; then ok "GstHarness unit tests ($(grep -c '\[       OK' "$tmp/err") passed)"
else bad "GstHarness unit tests"; fi

# ------------------------------------------------------------ gst-inspect
if gst-inspect-1.0 dhpsfdepth >"$tmp/inspect" 2>"$tmp/err"; then
    miss=
    for w in "SINK: 'sink'" "SRC: 'depth'" "SRC: 'image'" "SRC: 'conf'" "SRC: 'sigma'" calibration conf-min max-sigma tile " q " threads \
        depth-unit wiener-snr wiener-sigma median GRAY16_LE video/x-bayer; do
        grep -q -- "$w" "$tmp/inspect" || miss="$miss [$w]"
    done
    if [ -z "$miss" ]; then ok "gst-inspect-1.0 dhpsfdepth lists pads and properties"
    else cp "$tmp/inspect" "$tmp/err"; bad "gst-inspect-1.0 dhpsfdepth lacks$miss"; fi
else bad "gst-inspect-1.0 dhpsfdepth"; fi

# ------------------------------------------------------------- the scene
W=384
H=256
sim_scene "$BD" "$tmp" $W $H || exit 1
CAL=$tmp/cal.txt
IMG=$tmp/scene/coded.pgm
"$PY" -c "from PIL import Image; Image.open('$IMG').save('$tmp/coded.png')" 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: no PNG of the coded frame (python3-pil: make gst installs it)"
    exit 1
}
# the reference: dhpsf-stream --z16 on the same frame from the fake camera
LD_PRELOAD=$FAKE FAKEV4L2_IMAGE=$IMG FAKEV4L2_FORMATS=GREY \
    "$STREAM" --device /dev/video0 --calib "$CAL" --frames 1 --z16 "$tmp/ref.z16" >/dev/null 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: dhpsf-stream --z16 on the fake device"
    exit 1
}
"$DHPSF" --calib "$CAL" --in "$IMG" --restored "$tmp/ref_restored.pgm" >/dev/null 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: dhpsf --restored"
    exit 1
}
valid=$("$PY" -c "
import numpy as np
d = np.fromfile('$tmp/ref.z16', '<u2')
print(int((d > 0).sum() * 100 // d.size))")
[ "$valid" -ge 30 ] || { echo "FAIL: the reference depth is only $valid % valid: nothing to compare"; exit 1; }

# -------------------------------------------------- filesrc ! pngdec ! ...
if launch filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$CAL" name=d \
    d.depth ! filesink location="$tmp/gst.z16" && cmp -s "$tmp/ref.z16" "$tmp/gst.z16"; then
    ok "pngdec ! dhpsfdepth: depth = dhpsf-stream --z16, byte for byte ($valid % valid)"
else
    [ -f "$tmp/gst.z16" ] && cmp "$tmp/ref.z16" "$tmp/gst.z16" >>"$tmp/err" 2>&1
    bad "pngdec ! dhpsfdepth: depth differs from dhpsf-stream --z16"
fi

if launch filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$CAL" name=d \
    d.depth ! queue ! filesink location="$tmp/gst2.z16" d.image ! queue ! filesink location="$tmp/img.raw" \
    d.conf ! queue ! filesink location="$tmp/conf.raw" &&
    cmp -s "$tmp/ref.z16" "$tmp/gst2.z16" &&
    "$PY" - "$tmp" $W $H >>"$tmp/err" 2>&1 <<'EOF'
import sys
import numpy as np
from PIL import Image
t, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
ref = np.asarray(Image.open(t + "/ref_restored.pgm"))
img = np.fromfile(t + "/img.raw", np.uint8)
conf = np.fromfile(t + "/conf.raw", "<u2")
depth = np.fromfile(t + "/gst2.z16", "<u2")
assert img.size == w * h and conf.size == w * h, (img.size, conf.size)
assert (img.reshape(h, w) == ref).all(), "restored differs from dhpsf --restored"
# confidence where depth is valid reaches the threshold (6 by default: 600)
assert conf[depth > 0].min() > 0, "zero confidence under a valid depth"
EOF
then
    ok "depth + image + conf pads: depth unchanged, image = dhpsf --restored, conf > 0 under valid depth"
else
    bad "depth + image + conf pads"
fi

# ------------------------------------------------ the sigma pad (issue 18)
# the pad's codes are the CLI's --sigma PFM at 0.01 mm a code (round half
# up, 1 for a valid σ below 0.005 mm, 0 where NaN), and 0 exactly where the
# depth pad is 0
if "$DHPSF" --calib "$CAL" --in "$IMG" --sigma "$tmp/ref_sigma.pfm" >/dev/null 2>"$tmp/err" &&
    launch filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$CAL" name=d \
        d.depth ! queue ! filesink location="$tmp/gs.z16" d.sigma ! queue ! filesink location="$tmp/sigma.raw" &&
    "$PY" - "$tmp" $W $H >>"$tmp/err" 2>&1 <<'EOF'
import sys
import numpy as np
t, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
with open(t + "/ref_sigma.pfm", "rb") as f:
    assert f.readline().strip() == b"Pf"
    pw, ph = map(int, f.readline().split())
    scale = float(f.readline())
    ref = np.fromfile(f, "<f4" if scale < 0 else ">f4").reshape(ph, pw)[::-1].reshape(-1)
sig = np.fromfile(t + "/sigma.raw", "<u2").astype(np.int64)
depth = np.fromfile(t + "/gs.z16", "<u2")
ref_z = np.fromfile(t + "/ref.z16", "<u2")
assert sig.size == w * h and ref.size == w * h, (sig.size, ref.size)
assert (depth == ref_z).all(), "linking the sigma pad moved the depth"
assert ((sig > 0) == (depth > 0)).all(), "sigma is 0 where depth is valid, or not 0 where it is not"
assert (np.isfinite(ref) == (depth > 0)).all(), "the CLI's sigma is NaN where the depth is valid"
v = depth > 0
assert v.sum() > 0, "no valid pixel"
want = np.clip(np.floor(ref[v].astype(np.float64) * 100 + 0.5), 1, 65535)
assert np.abs(sig[v] - want).max() <= 1, np.abs(sig[v] - want).max()
print("median sigma %.2f mm" % (np.median(sig[v]) / 100))
EOF
then
    ok "sigma pad = dhpsf --sigma in 0.01 mm codes, 0 exactly where depth is 0 ($(tail -1 "$tmp/err"))"
else
    bad "sigma pad"
fi
# max-sigma: a tighter limit than the pixels' median σ invalidates pixels,
# and no valid pixel is left above it
if launch filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$CAL" max-sigma=0.5 \
        name=d d.depth ! queue ! filesink location="$tmp/ms.z16" d.sigma ! queue ! filesink location="$tmp/ms.raw" &&
    "$PY" - "$tmp" >>"$tmp/err" 2>&1 <<'EOF'
import sys
import numpy as np
t = sys.argv[1]
d, s, ref = (np.fromfile(t + f, "<u2") for f in ("/ms.z16", "/ms.raw", "/ref.z16"))
assert (d > 0).sum() < (ref > 0).sum(), ((d > 0).sum(), (ref > 0).sum())
assert ((s > 0) == (d > 0)).all()
assert s.max() <= 50, s.max()
print("%d of %d valid pixels kept" % ((d > 0).sum(), (ref > 0).sum()))
EOF
then
    ok "max-sigma=0.5: $(tail -1 "$tmp/err"), none with σ above 0.5 mm"
else
    bad "max-sigma=0.5"
fi

# ------------------------------------- 16-bit PNGs in mm (README, docs)
# the documented pngenc branch: depth-unit=1mm, videoconvert to GRAY16_BE
# (pngenc's only 16-bit grey); each PNG is 16-bit grey and holds the depth
# pad's samples, which are the 0.1 mm reference's within a rounding
rm -f "$tmp"/mm_*.png
if launch filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$CAL" depth-unit=1mm \
    name=d d.depth ! tee name=t ! queue ! filesink location="$tmp/mm.z16" t. ! queue ! videoconvert ! \
    video/x-raw,format=GRAY16_BE ! pngenc ! multifilesink location="$tmp/mm_%05d.png" &&
    "$PY" - "$tmp" $W $H >>"$tmp/err" 2>&1 <<'EOF'
import sys
import numpy as np
from PIL import Image
t, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
im = Image.open(t + "/mm_00000.png")
assert im.mode in ("I", "I;16", "I;16B"), im.mode
png = np.asarray(im).astype(np.int64)
raw = np.fromfile(t + "/mm.z16", "<u2").astype(np.int64)
ref = np.fromfile(t + "/ref.z16", "<u2").astype(np.int64)
assert png.shape == (h, w) and raw.size == w * h, (png.shape, raw.size)
assert (png.reshape(-1) == raw).all(), "PNG differs from the depth pad"
assert ((raw > 0) == (ref > 0)).all(), "valid pixels differ from the 0.1 mm output"
assert np.abs(raw - (ref + 5) // 10).max() <= 1, np.abs(raw - (ref + 5) // 10).max()
EOF
then
    ok "depth-unit=1mm ! videoconvert ! GRAY16_BE ! pngenc: 16-bit PNG = the depth pad = --z16 / 10"
else
    bad "depth-unit=1mm ! pngenc (the documented PNG branch)"
fi

# --------------------------------------------- v4l2src on the fake device
# GStreamer's v4l2src stat()s the device (it must be a character device) and
# streams on a dup() of its descriptor: the fake intercepts /dev/null, which
# is one, and follows dup(). Depth equals dhpsf-stream --z16 on the same
# device, for grey, 16-bit grey and a Bayer mosaic (the fake pads every row,
# so the strides are not the default ones).
for c in GREY:video/x-raw,format=GRAY8 Y16:video/x-raw,format=GRAY16_LE RGGB:video/x-bayer,format=rggb; do
    fcc=${c%%:*}
    caps=${c#*:}
    LD_PRELOAD=$FAKE FAKEV4L2_IMAGE=$IMG FAKEV4L2_FORMATS=$fcc \
        "$STREAM" --device /dev/video0 --calib "$CAL" --frames 2 --z16 "$tmp/ref_$fcc.z16" >/dev/null 2>"$tmp/err" ||
        { bad "dhpsf-stream --format $fcc"; continue; }
    if LD_PRELOAD=$FAKE FAKEV4L2_DEVICE=/dev/null FAKEV4L2_IMAGE=$IMG FAKEV4L2_FORMATS=$fcc \
        launch v4l2src device=/dev/null num-buffers=2 ! "$caps" ! dhpsfdepth calibration="$CAL" name=d \
        d.depth ! filesink location="$tmp/v4l2_$fcc.z16" && cmp -s "$tmp/ref_$fcc.z16" "$tmp/v4l2_$fcc.z16"; then
        ok "v4l2src ($fcc, fake device) ! dhpsfdepth: 2 frames = dhpsf-stream --z16"
    else
        bad "v4l2src ($fcc, fake device) ! dhpsfdepth"
    fi
done

# ----------------------------------------------------- formats (videotestsrc)
for f in GRAY8 GRAY16_LE RGB; do
    case $f in GRAY8) bpp=1 ;; GRAY16_LE) bpp=2 ;; RGB) bpp=3 ;; esac
    # width 322: GStreamer pads rows of 322*bpp bytes to a multiple of 4
    if launch videotestsrc num-buffers=3 pattern=snow ! video/x-raw,format=$f,width=322,height=241 ! \
        dhpsfdepth calibration="$CAL" tile=64 name=d d.depth ! queue ! filesink location="$tmp/d_$f" \
        d.image ! queue ! video/x-raw,format=$f ! videoconvert ! video/x-raw,format=GRAY8 ! \
        filesink location="$tmp/i_$f"; then
        ds=$(wc -c <"$tmp/d_$f")
        is=$(wc -c <"$tmp/i_$f")
        # GRAY16_LE rows of 644 bytes, GRAY8 rows padded to 324
        if [ "$ds" -eq $((3 * 644 * 241)) ] && [ "$is" -eq $((3 * 324 * 241)) ]; then ok "videotestsrc $f: 3 frames on depth and image"
        else echo "depth $ds bytes, image $is bytes" >"$tmp/err"; bad "videotestsrc $f: sizes"; fi
    else
        bad "videotestsrc $f"
    fi
done

# ----------------------------------------------------------------- errors
# expect NAME TEXT PIPELINE...: the pipeline fails with an element error
# posted by dhpsfdepth itself, whose message holds TEXT
expect_error() {
    name=$1
    text=$2
    shift 2
    if launch "$@"; then bad "$name: the pipeline succeeded"
    elif grep -q "^ERROR: from element .*GstDhpsfDepth:[^:]*: .*$text" "$tmp/err"; then
        ok "$name: exit != 0, element error '$text'"
    else bad "$name: no element error from dhpsfdepth with '$text'"; fi
}
echo "dhpsf-calibration 1
sigma_px nonsense" >"$tmp/bad.txt"
expect_error "no calibration" "No calibration" \
    filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth name=d d.depth ! fakesink
expect_error "bad calibration" "Bad calibration .*bad.txt:2" \
    filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$tmp/bad.txt" ! fakesink
expect_error "missing calibration file" "Cannot read the calibration" \
    filesrc location="$tmp/coded.png" ! pngdec ! videoconvert ! dhpsfdepth calibration="$tmp/none.txt" ! fakesink
expect_error "frame smaller than a tile" "Frame 64x48 is smaller than the 128x128 tile" \
    videotestsrc num-buffers=2 ! video/x-raw,format=GRAY8,width=64,height=48 ! dhpsfdepth calibration="$CAL" ! fakesink

# the calibration is read as the CLI reads it: at most 4 MiB, from a regular
# file; an endless device or a FIFO nobody writes is an error on the bus, not
# a pipeline eating memory or blocked (the limits only keep a regression from
# taking the machine down)
mkfifo "$tmp/cal.fifo"
head -c 5000000 /dev/zero | tr '\000' '#' >"$tmp/big.txt"
LAUNCH_TIMEOUT=20
LAUNCH_VMEM=1500000
expect_error "calibration=/dev/zero" "Cannot read the calibration: /dev/zero: not a regular file (a character device)" \
    videotestsrc num-buffers=1 ! video/x-raw,format=GRAY8,width=256,height=256 ! dhpsfdepth calibration=/dev/zero ! fakesink
expect_error "calibration=FIFO" "Cannot read the calibration: .*cal.fifo: not a regular file (a FIFO)" \
    videotestsrc num-buffers=1 ! video/x-raw,format=GRAY8,width=256,height=256 ! dhpsfdepth calibration="$tmp/cal.fifo" ! fakesink
expect_error "calibration=a directory" "Cannot read the calibration: .*: not a regular file (a directory)" \
    videotestsrc num-buffers=1 ! video/x-raw,format=GRAY8,width=256,height=256 ! dhpsfdepth calibration="$tmp" ! fakesink
expect_error "calibration over 4 MiB" "Cannot read the calibration: .*big.txt: larger than 4194304 bytes" \
    videotestsrc num-buffers=1 ! video/x-raw,format=GRAY8,width=256,height=256 ! dhpsfdepth calibration="$tmp/big.txt" ! fakesink
unset LAUNCH_TIMEOUT LAUNCH_VMEM

[ "$failed" -eq 0 ] || { echo "$failed failed"; exit 1; }
echo "all passed"
