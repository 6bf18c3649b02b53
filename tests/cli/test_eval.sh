#!/bin/sh
# A subset of make eval's benchmark with bounds (part of make check), so a
# regression in depth or restoration fails CI: three development cases on
# the paper's element (grey 2 mm, RGB 5 mm, Bayer 5 mm calibration; real
# photographs), ours and the paper's method at M = 256, scored per pixel by
# eval/run.py; bounds a little below what they reach (docs/accuracy.md).
# Also: the design's numbers, and the simulator is deterministic for a seed.
# About a minute of CPU.
B=${B:-build}
PY=${EVAL_PY:-/usr/bin/python3}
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
here=$(dirname "$0")/../..

if ! (cd "$here" && B="$B" "$PY" eval/run.py --cases c16,c28,c13 --sets ours256,paper256 --out "$OUT") \
    >"$OUT/table.md" 2>"$OUT/err"; then
    cat "$OUT/err"
    echo "eval_test: eval/run.py failed"
    exit 1
fi
grep '^| c[0-9]' "$OUT/table.md"
"$PY" "$here/eval/check.py" "$OUT/results.json" $(cat "$here/eval/check-bounds.txt" | grep -v '^#') ||
    fails=$((fails + 1))

# the element: what the design reports
d=$OUT/elA/design.txt
rot=$(sed -n 's/^rotation: \(-*[0-9.]*\) deg.*/\1/p' "$d" | tr -d -)
sep=$(sed -n 's/^lobe separation: \([0-9.]*\) px.*/\1/p' "$d")
share=$(sed -n 's/^two main lobes .*: \([0-9.]*\)% of the energy.*/\1/p' "$d")
if awk -v r="$rot" -v s="$sep" -v e="$share" 'BEGIN { exit !(r >= 150 && r <= 180 && s >= 12 && s <= 22 && e >= 30) }'; then
    echo "ok   design: rotation $rot deg, separation $sep px, lobes $share%"
else
    echo "FAIL design: rotation $rot deg (150..180), separation $sep px (12..22), lobes $share% (>= 30)"
    fails=$((fails + 1))
fi

# determinism: the same seed gives the same bytes
for k in 1 2; do
    "$SIM" scene --out "$OUT/det$k" --cgh "$OUT/elA/cgh.pfm" --size 192x128 --shape slant --texture noise \
        --seed 3 >/dev/null || fails=$((fails + 1))
done
if cmp -s "$OUT/det1/coded.pgm" "$OUT/det2/coded.pgm" && cmp -s "$OUT/det1/allfocus.pgm" "$OUT/det2/allfocus.pgm"; then
    echo "ok   deterministic for a seed"
else
    echo "FAIL the same seed gave different images"
    fails=$((fails + 1))
fi

[ "$fails" -eq 0 ]
