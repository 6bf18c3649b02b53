#!/bin/sh
# Fixed against float (make eval, after eval/run.py made the scenes): the
# same frames through build/dhpsf and build/fixed/dhpsf at the defaults
# (M = 256, q = 4), compared tile by tile (θ, p, valid, σ within 5 %) and pixel by pixel
# (restored PSNR) with dhpsf-agree. Cases: out/eval/agree.txt.
set -eu
B=${B:-build}
E=${E:-out/eval}
F=${F:-build/fixed}
[ -s "$E/agree.txt" ] || { echo "agree: run eval/run.py first (no $E/agree.txt)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo
echo "## Fixed-point against float (the benchmark's frames, defaults, tile 256, q 4)"
echo
echo "| case | tiles | same valid/invalid % | both valid | θ within 0.5° % | p within 0.1 px % | σ within 5 % % | max Δθ ° | max Δp px | restored PSNR fixed vs float dB |"
echo "|---|---|---|---|---|---|---|---|---|---|"
while read -r id in cal extra; do
  ext=pfm
  for a in float fixed; do
    bin=$B/dhpsf; [ $a = fixed ] && bin=$F/dhpsf
    # shellcheck disable=SC2086
    $bin --calib "$cal" --in "$in" --tile 256 --q 4 $extra --tiles "$tmp/$a.csv" --restored "$tmp/$a.$ext" >/dev/null
  done
  "$B/dhpsf-agree" "$tmp/float.csv" "$tmp/fixed.csv" "$tmp/float.$ext" "$tmp/fixed.$ext" > "$tmp/r.txt"
  v() { awk -v k="$1" '$1 == k {print $2}' "$tmp/r.txt"; }
  echo "| $id | $(v tiles) | $(v same_valid) | $(v both_valid) | $(v theta_within_0.5deg) | $(v p_within_0.1px) | $(v sigma_within_5pct) | $(v max_dtheta) | $(v max_dp) | $(v restored_psnr) |"
done < "$E/agree.txt"
