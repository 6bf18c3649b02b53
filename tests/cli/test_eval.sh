#!/bin/sh
# End to end on the physical simulator: CGH design, calibration stack,
# calibration, two simulated scenes (textured steps; flat untextured
# regions), dhpsf, per-tile evaluation, with bounds a little below what the
# pipeline reaches (docs/accuracy.md), so that a regression fails. Also: the
# simulator is deterministic for a seed. About 15 s.
B=${B:-build}
SIM=$B/dhpsf-sim
for t in "$SIM" "$B/dhpsf-calib" "$B/dhpsf"; do
    [ -x "$t" ] || {
        echo "eval_test: missing $t"
        exit 1
    }
done
OUT=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-eval.XXXXXX") || exit 1
trap 'rm -rf "$OUT"' EXIT INT TERM
fails=0

check() { # check FILE KEY OP BOUND
    v=$(awk -v k="$2" '$1 == k { print $2 }' "$1")
    if awk -v v="$v" -v b="$4" -v op="$3" 'BEGIN {
        if (v == "" || v == "nan") exit 1
        if (op == ">=") exit !(v + 0 >= b + 0)
        exit !(v + 0 <= b + 0) }'; then
        echo "ok   $(basename "$(dirname "$1")") $2 = $v ($3 $4)"
    else
        echo "FAIL $(basename "$(dirname "$1")") $2 = ${v:-missing} (want $3 $4)"
        fails=$((fails + 1))
    fi
}

if ! EVAL_QUICK=1 OUT="$OUT" B="$B" sh "$(dirname "$0")/../../scripts/eval.sh" >"$OUT/table.md" 2>"$OUT/err"; then
    cat "$OUT/err"
    echo "eval_test: scripts/eval.sh failed"
    exit 1
fi
cat "$OUT/table.md"

# the element: what the design reports
d=$OUT/cgh/design.txt
rot=$(sed -n 's/^rotation: \(-*[0-9.]*\) deg.*/\1/p' "$d" | tr -d -)
sep=$(sed -n 's/^lobe separation: \([0-9.]*\) px.*/\1/p' "$d")
share=$(sed -n 's/^two main lobes .*: \([0-9.]*\)% of the energy.*/\1/p' "$d")
if awk -v r="$rot" -v s="$sep" -v e="$share" 'BEGIN { exit !(r >= 150 && r <= 180 && s >= 12 && s <= 22 && e >= 30) }'; then
    echo "ok   design: rotation $rot deg, separation $sep px, lobes $share%"
else
    echo "FAIL design: rotation $rot deg (150..180), separation $sep px (12..22), lobes $share% (>= 30)"
    fails=$((fails + 1))
fi

s=$OUT/steps/ours.txt
check "$s" single_depth_valid ">=" 60
check "$s" within_2mm ">=" 85
check "$s" rmse "<=" 1.6
check "$s" worst "<=" 4
check "$s" psnr_restored ">=" 19
f=$OUT/flat/ours.txt
check "$f" flat_valid "<=" 12
check "$f" within_2mm ">=" 80
for r in "$s" "$f"; do
    g=$(awk '$1 == "psnr_restored" { r = $2 } $1 == "psnr_coded" { c = $2 } END { printf "%.2f", r - c }' "$r")
    if awk -v g="$g" 'BEGIN { exit !(g >= 2.8) }'; then
        echo "ok   $(basename "$(dirname "$r")") restored - coded = $g dB (>= 2.8)"
    else
        echo "FAIL $(basename "$(dirname "$r")") restored - coded = $g dB (want >= 2.8)"
        fails=$((fails + 1))
    fi
done

# determinism: the same seed gives the same bytes
for k in 1 2; do
    "$SIM" scene --out "$OUT/det$k" --cgh "$OUT/cgh/cgh.pfm" --size 192x128 --shape slant --texture noise \
        --seed 3 >/dev/null || fails=$((fails + 1))
done
if cmp -s "$OUT/det1/coded.pgm" "$OUT/det2/coded.pgm" && cmp -s "$OUT/det1/allfocus.pgm" "$OUT/det2/allfocus.pgm"; then
    echo "ok   deterministic for a seed"
else
    echo "FAIL the same seed gave different images"
    fails=$((fails + 1))
fi

[ "$fails" -eq 0 ]
