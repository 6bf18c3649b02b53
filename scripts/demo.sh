#!/bin/sh
# make demo: simulated calibration stack -> calibration -> simulated scene
# (depth steps on dead leaves) -> depth map + restored image -> error figures.
# Everything goes to out/demo/. Needs B (build dir) with dhpsf-sim, dhpsf-calib, dhpsf.
set -e

B=${B:-build}
OUT=out/demo
SIM=$B/dhpsf-sim
CALIB=$B/dhpsf-calib
DHPSF=$B/dhpsf
# Calibrated range; the scene lies inside it (960..1040 mm). dhpsf colours
# depth.png over the calibration's range, so truth.png uses the same one.
Z0=950
Z1=1050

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

step "calibration stack" "$SIM" stack --out "$OUT/stack" --z0 $Z0 --z1 $Z1
step "calibration" "$CALIB" --stack "$OUT/stack/stack.csv" --out "$OUT/cal.txt"
step "scene" "$SIM" scene --out "$OUT/scene" --texture leaves --shape steps --size 512x512
step "depth + restoration" "$DHPSF" --calib "$OUT/cal.txt" --in "$OUT/scene/coded.pgm" \
    --depth "$OUT/depth.pfm" --depth-png "$OUT/depth.png" \
    --restored "$OUT/restored.pgm" --conf "$OUT/conf.pfm"
for f in depth.pfm restored.pgm conf.pfm; do
    [ -s "$OUT/$f" ] || fail "dhpsf did not write $OUT/$f"
done
step "comparison" sh -c '"$1" compare --truth "$2/scene/truth_depth.pfm" --depth "$2/depth.pfm" \
    --restored "$2/restored.pgm" --target "$2/scene/allfocus.pgm" --coded "$2/scene/coded.pgm" \
    >"$2/report.txt"' sh "$SIM" "$OUT"
step "previews" sh -c '"$1" png "$2/scene/coded.pgm" "$2/coded.png" &&
    "$1" png "$2/scene/truth_depth.pfm" "$2/truth.png" --range "$3" &&
    "$1" png "$2/restored.pgm" "$2/restored.png"' sh "$SIM" "$OUT" "$Z0:$Z1"
t1=$(now)

echo
echo "== depth against truth, restoration against the all-in-focus image"
cat "$OUT/report.txt"
echo
echo "total $(elapsed "$t0" "$t1") s"
echo
echo "== files written"
find "$OUT" -type f | sort
