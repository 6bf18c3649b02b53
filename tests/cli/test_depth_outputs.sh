#!/bin/sh
# The depth outputs camera users read with other tools (docs/outputs.md),
# read back by standard readers — Pillow for PNG, meshio for PLY, Python's
# json — and checked against the tools' own float outputs:
#  - dhpsf --depth-png16: 16-bit grey PNG, the input's size, millimetres
#    (round half up of the --depth PFM), 0 exactly where the PFM is NaN;
#  - dhpsf --ply --intrinsics: one vertex per valid pixel, z = the PFM's depth,
#    x and y by the pinhole model of the camera file, intensity = the
#    restored image, confidence = the --conf PFM, sigma = the --sigma PFM;
#  - dhpsf --sigma: float32 mm, the input's size, NaN exactly where the depth
#    PFM is NaN, positive and at most the default max_sigma_mm (12) elsewhere; the
#    --tiles CSV's sigma_mm column NaN exactly on invalid tiles;
#  - dhpsf-stream (fake V4L2 device) --z16 FILE --depth-png16 DIR --intrinsics:
#    FILE.json and DIR/stream.json (depth scale, units, size, intrinsics, the
#    calibration's identity = the same CRC for its text and blob forms, frame
#    count), FILE.frames.csv and DIR/frames.csv (one row per frame, the
#    driver's monotonic timestamps, increasing), PNG frames = the z16 frames
#    in mm;
#  - bad uses: --ply without --intrinsics (exit 2), a bad camera file (exit 1,
#    the line named).
# Exit 77 while the tools are not built.
#   B=build sh tests/cli/test_depth_outputs.sh

B=${B:-build}
. "$(dirname "$0")/../support/built.sh"
need_built "$B" dhpsf dhpsf-stream dhpsf-sim dhpsf-calib dhpsf-caltool tests/fakev4l2.so || exit 77
BD=$(cd "$B" && pwd)
PY=/usr/bin/python3
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-outputs.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
. "$(dirname "$0")/../support/shelltest.sh"
"$PY" -c "import numpy, PIL, meshio" 2>"$tmp/err" || {
    cat "$tmp/err"
    echo "FAIL: python3-numpy, python3-pil and python3-meshio are needed (make check installs them)"
    exit 1
}

# ------------------------------------------------------------- the scene
W=384
H=256
sim_scene "$BD" "$tmp" $W $H || exit 1
"$BD/dhpsf-caltool" convert "$tmp/cal.txt" "$tmp/cal.dhpc" >"$tmp/log" 2>&1 || {
    cat "$tmp/log"
    echo "FAIL: dhpsf-caltool convert"
    exit 1
}
IMG=$tmp/scene/coded.pgm
printf 'dhpsf-camera 1\n# the paper'"'"'s demonstrator, focused near 1 m\nfocal_mm 90.5\npixel_um 1.4\n' >"$tmp/cam.txt"

# ----------------------------------------------------------- dhpsf (one frame)
if "$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --depth "$tmp/d.pfm" --conf "$tmp/c.pfm" \
    --sigma "$tmp/s.pfm" --tiles "$tmp/t.csv" --restored "$tmp/r.pfm" --depth-png16 "$tmp/d16.png" --ply "$tmp/cloud.ply" \
    --intrinsics "$tmp/cam.txt" >/dev/null 2>"$tmp/err"; then
    if "$PY" - "$tmp" $W $H >"$tmp/err" 2>&1 <<'EOF'; then
import sys
import numpy as np
from PIL import Image
import meshio
t, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])

def pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        cw, ch = map(int, f.readline().split())
        scale = float(f.readline())
        n = 3 if kind == b"PF" else 1
        a = np.fromfile(f, "<f4" if scale < 0 else ">f4").reshape(ch, cw, n)
    return a[::-1, :, 0].astype(np.float64)  # bottom row first in the file

depth, conf, rest, sig = pfm(t + "/d.pfm"), pfm(t + "/c.pfm"), pfm(t + "/r.pfm"), pfm(t + "/s.pfm")
valid = np.isfinite(depth) & (depth > 0)
assert valid.sum() > 0.3 * w * h, valid.sum()
assert sig.shape == depth.shape, sig.shape
assert (np.isnan(sig) == np.isnan(depth)).all(), "sigma NaN is not exactly depth NaN"
assert (sig[valid] > 0).all() and (sig[valid] <= 12.0 + 1e-6).all(), "sigma outside (0, max_sigma_mm]"
tiles = np.genfromtxt(t + "/t.csv", delimiter=",", names=True)
assert "sigma_mm" in tiles.dtype.names, tiles.dtype.names
assert (np.isnan(tiles["sigma_mm"]) == (tiles["valid"] == 0)).all(), "tile sigma NaN is not exactly invalid"
print("sigma: %d valid pixels, median %.3f mm, max %.3f mm" % (valid.sum(), np.median(sig[valid]), sig[valid].max()))

png = Image.open(t + "/d16.png")
assert png.size == (w, h), png.size
assert png.mode in ("I;16", "I;16B", "I"), png.mode
mm = np.asarray(png).astype(np.int64)
want = np.where(valid, np.floor(np.where(valid, depth, 0) + 0.5), 0).astype(np.int64)
assert ((mm == 0) == ~valid).all(), "0 is not exactly the invalid pixels"
assert (mm == want).all(), "PNG16 is not the depth in mm: max diff %d" % abs(mm - want).max()
print("png16: %dx%d, %s, %d valid pixels, %d..%d mm" % (w, h, png.mode, valid.sum(), mm[valid].min(), mm[valid].max()))

cloud = meshio.read(t + "/cloud.ply")
p = cloud.points.astype(np.float64)
assert p.shape == (valid.sum(), 3), p.shape
vv, uu = np.nonzero(valid)  # row-major, as the file
z = depth[valid]
k = 1.4e-3 / 90.5
cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
assert np.allclose(p[:, 2], z, rtol=1e-6), "z"
assert np.allclose(p[:, 0], (uu - cx) * k * z, atol=1e-3), "x"
assert np.allclose(p[:, 1], (vv - cy) * k * z, atol=1e-3), "y"
assert np.allclose(cloud.point_data["intensity"], rest[valid], atol=1e-4), "intensity"
assert np.allclose(cloud.point_data["confidence"], conf[valid], atol=1e-4), "confidence"
assert np.allclose(cloud.point_data["sigma"], sig[valid], atol=1e-6), "sigma"
print("ply: %d points, x %.1f..%.1f mm, z %.1f..%.1f mm" % (len(p), p[:, 0].min(), p[:, 0].max(), z.min(), z.max()))
EOF
        ok "dhpsf --depth-png16 and --ply read back by Pillow and meshio: $(tr '\n' ';' <"$tmp/err")"
    else
        bad "dhpsf --depth-png16 / --ply read back"
    fi
else
    bad "dhpsf --depth-png16 --ply"
fi

# --max-sigma: none keeps at least the default's pixels, 0.001 mm none; every σ shown within the limit
if "$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --depth-only --max-sigma none --depth "$tmp/dn.pfm" --sigma "$tmp/sn.pfm" \
       >/dev/null 2>"$tmp/err" &&
   "$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --depth-only --max-sigma 1.5 --depth "$tmp/dm.pfm" --sigma "$tmp/sm.pfm" \
       >/dev/null 2>>"$tmp/err" &&
   "$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --depth-only --max-sigma 0.001 --depth "$tmp/dt.pfm" >/dev/null 2>>"$tmp/err" &&
   "$PY" - "$tmp" >"$tmp/err" 2>&1 <<'EOF2'; then
import sys
import numpy as np
t = sys.argv[1]
def pfm(path):
    with open(path, "rb") as f:
        f.readline(); cw, ch = map(int, f.readline().split()); scale = float(f.readline())
        return np.fromfile(f, "<f4" if scale < 0 else ">f4").reshape(ch, cw)
d0, dn, dm, dt, sm = pfm(t + "/d.pfm"), pfm(t + "/dn.pfm"), pfm(t + "/dm.pfm"), pfm(t + "/dt.pfm"), pfm(t + "/sm.pfm")
v0, vn, vm = np.isfinite(d0).sum(), np.isfinite(dn).sum(), np.isfinite(dm).sum()
assert vn >= v0 >= vm, (vn, v0, vm)
assert np.isfinite(dt).sum() == 0, np.isfinite(dt).sum()
assert (sm[np.isfinite(sm)] <= 1.5 + 1e-6).all(), sm[np.isfinite(sm)].max()
print("valid pixels: no limit %d, default %d, 1.5 mm %d, 0.001 mm 0" % (vn, v0, vm))
EOF2
    ok "dhpsf --max-sigma: $(tr '\n' ';' <"$tmp/err")"
else
    bad "dhpsf --max-sigma: $(tr '\n' ';' <"$tmp/err")"
fi

"$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --ply "$tmp/x.ply" >/dev/null 2>"$tmp/err"
rc=$?
if [ $rc -eq 2 ] && grep -q "intrinsics" "$tmp/err" && [ ! -e "$tmp/x.ply" ]; then ok "--ply without --intrinsics: exit 2, says so"
else bad "--ply without --intrinsics (exit $rc)"; fi
printf 'dhpsf-camera 1\nfocal_mm 90\npixel_um -3\n' >"$tmp/badcam.txt"
"$BD/dhpsf" --calib "$tmp/cal.txt" --in "$IMG" --ply "$tmp/x.ply" --intrinsics "$tmp/badcam.txt" >/dev/null 2>"$tmp/err"
rc=$?
if [ $rc -eq 1 ] && grep -q "badcam.txt:3: pixel_um" "$tmp/err" && [ ! -e "$tmp/x.ply" ]; then ok "bad camera file: exit 1, names line 3"
else bad "bad camera file (exit $rc)"; fi

# -------------------------------------------------- dhpsf-stream, sidecars
stream_run() { # NAME CAL: 3 frames from the fake device
    LD_PRELOAD=$BD/tests/fakev4l2.so FAKEV4L2_IMAGE=$IMG FAKEV4L2_FORMATS=GREY FAKEV4L2_FPS=200 \
        "$BD/dhpsf-stream" --device /dev/video0 --calib "$2" --frames 3 --quiet --z16 "$tmp/$1.z16" \
        --depth-png16 "$tmp/$1_png" --intrinsics "$tmp/cam.txt" >/dev/null 2>"$tmp/err"
}
if stream_run s "$tmp/cal.txt" && stream_run b "$tmp/cal.dhpc"; then
    if "$PY" - "$tmp" $W $H >"$tmp/err" 2>&1 <<'EOF'; then
import json, sys
import numpy as np
from PIL import Image
t, w, h = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
js = json.load(open(t + "/s.z16.json"))
jp = json.load(open(t + "/s_png/stream.json"))
jb = json.load(open(t + "/b.z16.json"))
for j, scale, fmt in ((js, 0.1, "z16"), (jp, 1.0, "png16")):
    assert j["format"] == fmt and j["width"] == w and j["height"] == h, j
    assert abs(j["depth_scale_mm"] - scale) < 1e-12 and j["depth_units"] == "mm" and j["invalid"] == 0, j
    assert j["byte_order"] == "little" and j["frames"] == 3, j
    assert j["intrinsics"]["focal_mm"] == 90.5 and j["intrinsics"]["pixel_um"] == 1.4, j
    assert j["intrinsics"]["principal_px"] == [(w - 1) / 2, (h - 1) / 2], j
    assert j["timestamps"]["clock"] == "CLOCK_MONOTONIC", j
    assert len(j["calibration"]["crc32"]) == 8, j
# the calibration's identity does not depend on its form
assert js["calibration"]["crc32"] == jb["calibration"]["crc32"], (js["calibration"], jb["calibration"])
for csv in (t + "/s.z16.frames.csv", t + "/s_png/frames.csv"):
    rows = [l.split(",") for l in open(csv).read().split("\n")[1:] if l]
    assert [int(r[0]) for r in rows] == [0, 1, 2], rows
    ts = [int(r[2]) for r in rows]
    assert all(b > a for a, b in zip(ts, ts[1:])) and ts[0] > 0, ts
z16 = np.fromfile(t + "/s.z16", "<u2").reshape(3, h, w).astype(np.int64)
for k in range(3):
    mm = np.asarray(Image.open(t + "/s_png/frame_%06d.png" % k)).astype(np.int64)
    assert ((mm == 0) == (z16[k] == 0)).all(), "invalid pixels differ"
    assert (abs(mm * 10 - z16[k]) <= 5).all(), "mm and 0.1 mm disagree"
print("sidecars: crc32 %s for text and blob; 3 frames, timestamps %s; png16 = z16/10" %
      (js["calibration"]["crc32"], js["timestamps"]["clock"]))
EOF
        ok "dhpsf-stream sidecars, timestamps, PNG16 frames: $(tr '\n' ';' <"$tmp/err")"
    else
        bad "dhpsf-stream sidecars"
    fi
else
    bad "dhpsf-stream --z16 --depth-png16 --intrinsics"
fi

[ "$failed" -eq 0 ] || { echo "$failed failed"; exit 1; }
echo "all passed"
