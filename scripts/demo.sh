#!/bin/sh
# make demo: design the CGH -> simulated calibration stack (Fourier optics of
# the designed element) -> calibration -> simulated scene (depth steps on
# dead leaves) -> depth map + restored image -> error figures and previews.
# Everything goes to out/demo/. Needs B (build dir) with dhpsf-sim, dhpsf-calib, dhpsf.
set -e

B=${B:-build}
OUT=out/demo
SIM=$B/dhpsf-sim
CALIB=$B/dhpsf-calib
DHPSF=$B/dhpsf
# The paper's demonstrator: f 83 mm, F/8.4, 1.4 um pixels, 550 nm, focus at
# 1 m (dhpsf-sim's defaults). Calibrated range; the scene lies inside it
# (950..1050 mm). dhpsf colours depth.png over the calibration's range, so
# truth.png uses the same one.
Z0=940
Z1=1060
TILE=128

fail() {
    echo "demo: $*" >&2
    exit 1
}

# Seconds with a fraction where date can (GNU), whole seconds otherwise.
now() {
    t=$(date +%s.%N 2>/dev/null) || t=
    case $t in
    '' | *N*) date +%s ;;
    *) echo "$t" ;;
    esac
}

elapsed() {
    awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'
}

# step LABEL CMD...: runs CMD, stops the demo with LABEL on failure.
step() {
    label=$1
    shift
    s0=$(now)
    "$@" || fail "$label failed (exit $?): $*"
    echo "demo: $label $(elapsed "$s0" "$(now)") s" >&2
}

for t in "$SIM" "$CALIB" "$DHPSF"; do
    [ -x "$t" ] || fail "missing $t (build with: make B=$B tools)"
done

rm -rf "$OUT"
mkdir -p "$OUT" || fail "cannot create $OUT"
t0=$(now)

# The design takes a couple of seconds; every later step reuses its files.
step "CGH design" "$SIM" design --out "$OUT/cgh"
CGH=$OUT/cgh/cgh.pfm
step "calibration stack" "$SIM" stack --out "$OUT/stack" --cgh "$CGH" --z0 $Z0 --z1 $Z1 --step 2
step "calibration" "$CALIB" --stack "$OUT/stack/stack.csv" --out "$OUT/cal.txt" --tile $TILE
step "scene" "$SIM" scene --out "$OUT/scene" --cgh "$CGH" --texture leaves --shape steps --bands 4 \
    --size 1024x512 --z-near 950 --z-far 1050
step "depth + restoration" "$DHPSF" --calib "$OUT/cal.txt" --in "$OUT/scene/coded.pgm" --tile $TILE --q 4 \
    --depth "$OUT/depth.pfm" --depth-png "$OUT/depth.png" --grid "$OUT/grid.pfm" \
    --restored "$OUT/restored.pgm" --conf "$OUT/conf.pfm"
for f in depth.pfm restored.pgm conf.pfm grid.pfm; do
    [ -s "$OUT/$f" ] || fail "dhpsf did not write $OUT/$f"
done
step "comparison" sh -c '"$1" compare --truth "$2/scene/truth_depth.pfm" --depth "$2/depth.pfm" \
    --restored "$2/restored.pgm" --target "$2/scene/allfocus.pgm" --coded "$2/scene/coded.pgm" \
    >"$2/report.txt" &&
    "$1" evaluate --scene "$2/scene" --grid "$2/grid.pfm" --tile "$3" --q 4 \
    --restored "$2/restored.pgm" >"$2/tiles.txt"' sh "$SIM" "$OUT" "$TILE"
step "previews" sh -c '"$1" png "$2/scene/coded.pgm" "$2/coded.png" &&
    "$1" png "$2/scene/truth_depth.pfm" "$2/truth.png" --range "$3" &&
    "$1" png "$2/scene/allfocus.pgm" "$2/allfocus.png" &&
    "$1" png "$2/restored.pgm" "$2/restored.png" &&
    "$1" montage "$2/montage.png" "$2/scene/coded.pgm" "$2/depth.pfm" "$2/restored.pgm" --zmin "$4" --zmax "$5"' \
    sh "$SIM" "$OUT" "$Z0:$Z1" "$Z0" "$Z1"
t1=$(now)

echo
echo "== the element (out/demo/cgh: cgh.png is the phase mask, psf_montage.png the PSF over z)"
grep -E '^(rotation|lobe separation|two main lobes)' "$OUT/cgh/design.txt" 2>/dev/null ||
    sed -n 's/^# //p' "$OUT/cgh/cgh.txt" | grep -E '^(rotation|lobe separation|two main lobes)'
echo
echo "== per depth tile (${TILE}x${TILE} every $((TILE / 4)) px) against the truth"
grep -v '^#' "$OUT/tiles.txt"
echo
echo "== per pixel: depth against truth, restoration against the all-in-focus image"
cat "$OUT/report.txt"
echo
echo "total $(elapsed "$t0" "$t1") s"
echo
echo "== files written"
find "$OUT" -type f ! -path "$OUT/stack/psf_*" | sort
echo "($(find "$OUT/stack" -name 'psf_*.pgm' | wc -l | tr -d ' ') calibration images in $OUT/stack/)"
