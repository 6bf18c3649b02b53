#!/bin/sh
# dhpsf-calib per-colour calibration: point-source stacks with known θ(z),
# p(z) per colour (tests/cli/calib_rgb_gen.c) give a 'channels 3' table close to
# the truth; three PGM stacks, their index CSV and one PPM stack with --rgb
# give the same table; the fit residuals are reported per colour; mismatched
# stacks are one-line errors.
B=${B:-build}
CALIB=$B/dhpsf-calib
TOOL=$B/dhpsf-caltool
CC=${CC:-cc}
here=$(cd "$(dirname "$0")" && pwd)
[ -x "$CALIB" ] || { echo "calib_rgb_test: build $CALIB first"; exit 1; }
T=$(mktemp -d "${TMPDIR:-/tmp}/calibrgb.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT INT TERM
fails=0
ok() { echo "ok   $*"; }
ko() { echo "FAIL $*"; fails=$((fails + 1)); }

"$CC" -std=c99 -O2 -Wall -Wextra -o "$T/gen" "$here/calib_rgb_gen.c" -lm || exit 1
mkdir -p "$T/s/rgb" "$T/s/R" "$T/s/G" "$T/s/B"
"$T/gen" "$T/s" || exit 1

if "$CALIB" --stack "$T/s/R/stack.csv,$T/s/G/stack.csv,$T/s/B/stack.csv" --out "$T/three.txt" >"$T/three.log"; then
    ok "three colour stacks"
    cat "$T/three.log"
else
    ko "three colour stacks"; cat "$T/three.log"
fi
"$CALIB" --stack "$T/s/rgb/stack.csv" --rgb --out "$T/rgb.txt" >"$T/rgb.log" && ok "one PPM stack with --rgb" || ko "--rgb"
"$CALIB" --stack "$T/s/channels.csv" --out "$T/index.txt" >/dev/null && ok "index CSV" || ko "index CSV"
cmp -s "$T/three.txt" "$T/rgb.txt" && ok "--rgb table = three-stack table" || ko "--rgb and three stacks differ"
cmp -s "$T/three.txt" "$T/index.txt" && ok "index table = three-stack table" || ko "index and three stacks differ"
grep -q '^channels 3$' "$T/three.txt" && ok "writes channels 3" || ko "no 'channels 3' line"
for c in R G B; do
    grep -q "^$c: z(theta) fit residual: cubic RMS [0-9.]* mm, max [0-9.]* mm; table leave-one-out RMS [0-9.]* mm, max [0-9.]* mm$" "$T/three.log" &&
        grep -q "^$c: z(theta) as a straight line" "$T/three.log" || ko "no residual line for $c"
done
[ -x "$TOOL" ] && { "$TOOL" --check "$T/three.txt" >/dev/null && ok "the table validates" || ko "invalid table"; }

# against the truth: θ within 0.5° (mod 180), p within 0.15 px, per colour
awk -v tol_t=0.5 -v tol_p=0.15 '
    FNR == NR { tz[FNR] = $1; for (k = 2; k <= 7; k++) t[FNR, k] = $k; nt = FNR; next }
    /^samples/ { rows = 1; next }
    /^end/ { rows = 0 }
    rows { r++; if ($1 != tz[r]) { print "z mismatch row " r; bad++ }
           for (k = 2; k <= 7; k += 2) {
               d = $k - t[r, k]; d -= 180 * int((d + (d >= 0 ? 90 : -90)) / 180)
               if (d < 0) d = -d; if (d > wt) wt = d
               e = $(k + 1) - t[r, k + 1]; if (e < 0) e = -e; if (e > wp) wp = e
           } }
    END { printf "worst theta error %.3f deg, worst p error %.3f px over %d rows\n", wt, wp, r
          exit (bad || r != nt || wt > tol_t || wp > tol_p) }' "$T/s/truth.txt" "$T/three.txt" >"$T/acc" &&
    ok "$(cat "$T/acc")" || { ko "accuracy: $(cat "$T/acc")"; }

# the single-table mode still works on the green PGMs
"$CALIB" --stack "$T/s/G/stack.csv" --out "$T/g.txt" >/dev/null && ! grep -q '^channels' "$T/g.txt" &&
    ok "one grey stack: one table" || ko "one grey stack"

expect_error() {
    want=$1; shift
    "$@" >"$T/out" 2>"$T/err"
    rc=$?
    if [ "$rc" -eq "$want" ] && [ "$(wc -l <"$T/err")" -eq 1 ]; then ok "error ($rc): $(cat "$T/err")"; else
        ko "expected exit $want and one line: $*; got $rc:"; cat "$T/err"; fi
}
sed '$d' "$T/s/B/stack.csv" >"$T/s/B/short.csv"
expect_error 1 "$CALIB" --stack "$T/s/R/stack.csv,$T/s/G/stack.csv,$T/s/B/short.csv" --out "$T/x.txt"
sed 's/^psf_03.pgm,965$/psf_03.pgm,966/' "$T/s/B/stack.csv" >"$T/s/B/moved.csv"
expect_error 1 "$CALIB" --stack "$T/s/R/stack.csv,$T/s/G/stack.csv,$T/s/B/moved.csv" --out "$T/x.txt"
expect_error 1 "$CALIB" --stack "$T/s/G/stack.csv" --rgb --out "$T/x.txt"
expect_error 2 "$CALIB" --stack "$T/s/R/stack.csv,$T/s/G/stack.csv" --out "$T/x.txt"
expect_error 2 "$CALIB" --stack "$T/s/channels.csv" --rgb --out "$T/x.txt"

echo
if [ "$fails" -eq 0 ]; then echo "calib_rgb_test: all passed"; exit 0; fi
echo "calib_rgb_test: $fails failed"
exit 1
