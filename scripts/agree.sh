#!/bin/sh
# Fixed against float (make eval, after scripts/eval.sh made the scenes):
# the same frames through build/dhpsf and build/fixed/dhpsf, compared tile
# by tile (θ, p, valid) and pixel by pixel (restored PSNR) with dhpsf-agree.
set -eu
B=${B:-build}
E=out/eval
[ -f "$E/cal.txt" ] || { echo "agree: run scripts/eval.sh first (no $E/cal.txt)" >&2; exit 1; }
F=build/fixed
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo
echo "## Fixed-point against float (same frames, default options, tile 128, q 4)"
echo
echo "| scene | tiles | same valid/invalid % | both valid | θ within 0.5° % | p within 0.1 px % | max Δθ ° | max Δp px | restored PSNR fixed vs float dB |"
echo "|---|---|---|---|---|---|---|---|---|"
for s in steps slant flat periodic rgb bayer; do
  d=$E/$s/scene
  [ -d "$d" ] || continue
  cal=$E/cal.txt; in=$d/coded.pgm; extra=""
  case $s in
    rgb) in=$d/coded.ppm; [ -f "$in" ] || in=$d/coded_rgb.ppm; [ -f "$E/cal_rgb.txt" ] && cal=$E/cal_rgb.txt ;;
    bayer) extra="--bayer RGGB"; [ -f "$E/cal_rgb.txt" ] && cal=$E/cal_rgb.txt ;;
  esac
  [ -f "$in" ] || continue
  for a in float fixed; do
    bin=$B/dhpsf; [ $a = fixed ] && bin=$F/dhpsf
    $bin --calib "$cal" --in "$in" --tile 128 --q 4 $extra --tiles "$tmp/$a.csv" --restored "$tmp/$a.pfm" >/dev/null
  done
  "$B/dhpsf-agree" "$tmp/float.csv" "$tmp/fixed.csv" "$tmp/float.pfm" "$tmp/fixed.pfm" > "$tmp/r.txt"
  v() { awk -v k="$1" '$1 == k {print $2}' "$tmp/r.txt"; }
  echo "| $s | $(v tiles) | $(v same_valid) | $(v both_valid) | $(v theta_within_0.5deg) | $(v p_within_0.1px) | $(v max_dtheta) | $(v max_dp) | $(v restored_psnr) |"
done
