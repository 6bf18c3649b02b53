#!/bin/sh
# dhpsf-calib from a stack of a textured plane (a random pattern moved along
# z, issue #18 item 4), on the simulator's two-lobe camera: the table it
# writes agrees with the point-source calibration of the same camera, and a
# scene processed with it is as right (within ±2 mm, invalid = miss) as with
# the point-source table; the tile it measures with is the one it suggests;
# --plane without --sigma, --sigma without --plane and an untextured plane
# are refused with a reason.
#   B=build sh tests/cli/test_calib_plane.sh
B=${B:-build}
. "$(dirname "$0")/../support/built.sh"
need_built "$B" dhpsf dhpsf-sim dhpsf-calib || exit 77
BD=$(cd "$B" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-plane.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
. "$(dirname "$0")/../support/shelltest.sh"
SIM=$BD/dhpsf-sim
"$SIM" --help 2>&1 | grep -q twolobe || { echo "FAIL: dhpsf-sim has no --psf twolobe"; exit 1; }
Z0=950 Z1=1050

# the point-source reference
"$SIM" stack --out "$tmp/ps" --psf twolobe --z0 $Z0 --z1 $Z1 --step 5 >"$tmp/err" 2>&1 || { cat "$tmp/err"; exit 1; }
"$BD/dhpsf-calib" --stack "$tmp/ps/stack.csv" --out "$tmp/ps.txt" -v >"$tmp/out" 2>"$tmp/err" ||
    { cat "$tmp/err"; echo "FAIL: point-source calibration"; exit 1; }
grep -q 'measured with the 128x128 tile the table suggests' "$tmp/err" && grep -q '^suggest tile 128$' "$tmp/ps.txt" &&
    ok "point sources: measured with the tile the table suggests (128)" ||
    { cp "$tmp/err" "$tmp/err.keep"; bad "the measurement tile is not the suggested one"; }
sigma=$(sed -n 's/^sigma_px //p' "$tmp/ps.txt")

# the textured plane: one frame per z, the same camera
echo "file,z_mm" >"$tmp/plane.csv"
z=$Z0
i=0
while [ $z -le $Z1 ]; do
    "$SIM" scene --out "$tmp/p$z" --psf twolobe --texture noise --shape steps --bands 1 --z-near $z --z-far $z \
        --size 256x256 --seed $((i + 11)) --photons 20000 >"$tmp/err" 2>&1 || { cat "$tmp/err"; exit 1; }
    echo "p$z/coded.pgm,$z" >>"$tmp/plane.csv"
    z=$((z + 5))
    i=$((i + 1))
done
if "$BD/dhpsf-calib" --stack "$tmp/plane.csv" --out "$tmp/tx.txt" --plane --sigma "$sigma" >"$tmp/out" 2>"$tmp/err"; then
    ok "textured plane: $(grep -c . "$tmp/plane.csv") frames calibrated ($(grep -m1 -i 'rotation' "$tmp/out" | sed 's/^ *//'))"
else
    bad "dhpsf-calib --plane on a textured-plane stack"
    exit 1
fi
# the two tables against each other: θ at every z, and p
/usr/bin/env awk -v lim_t=1.2 -v lim_p=0.25 '
    FNR == 1 { f++ }
    /^samples/ { on[f] = 1; next }
    /^end/ { on[f] = 0 }
    on[f] && NF == 3 { t[f, $1] = $2; p[f, $1] = $3; if (f == 1) zs[$1] = 1 }
    END {
        n = 0; mt = 0; mp = 0
        for (z in zs) if ((2, z) in t) {
            d = t[1, z] - t[2, z]; if (d < 0) d = -d; if (d > mt) mt = d
            e = p[1, z] - p[2, z]; if (e < 0) e = -e; if (e > mp) mp = e
            n++
        }
        printf "%d distances, theta within %.2f deg, p within %.3f px\n", n, mt, mp
        exit !(n >= 10 && mt <= lim_t && mp <= lim_p)
    }' "$tmp/ps.txt" "$tmp/tx.txt" >"$tmp/cmp" && ok "the tables agree: $(cat "$tmp/cmp")" ||
    { cp "$tmp/cmp" "$tmp/err"; bad "textured-plane and point-source tables differ: $(cat "$tmp/cmp")"; }

# a steps scene through both tables
"$SIM" scene --out "$tmp/scene" --psf twolobe --texture leaves --shape steps --bands 4 --z-near 960 --z-far 1040 \
    --size 512x384 --seed 5 >"$tmp/err" 2>&1 || { cat "$tmp/err"; exit 1; }
for t in ps tx; do
    "$BD/dhpsf" --calib "$tmp/$t.txt" --in "$tmp/scene/coded.pgm" --depth "$tmp/$t.pfm" --threads 1 >/dev/null 2>"$tmp/err" ||
        { bad "dhpsf with the $t table"; continue; }
    "$SIM" compare --truth "$tmp/scene/truth_depth.pfm" --depth "$tmp/$t.pfm" >"$tmp/$t.cmp" 2>"$tmp/err" || bad "compare $t"
done
# within ±2 mm of all pixels, an invalid one a miss (compare gives shares of the valid ones)
w2() { awk '$1 == "valid" { v = $2 } $1 == "within_2mm" { w = $2 } END { if (v != "" && w != "") printf "%.1f", v * w / 100 }' "$1"; }
a=$(w2 "$tmp/ps.cmp") b=$(w2 "$tmp/tx.cmp")
if [ -n "$a" ] && [ -n "$b" ] && awk -v a="$a" -v b="$b" 'BEGIN { exit !(b >= a - 3) }'; then
    ok "a steps scene: within 2 mm $b % with the textured-plane table, $a % with the point-source one"
else
    cat "$tmp/ps.cmp" "$tmp/tx.cmp" >"$tmp/err"
    bad "the textured-plane table processes worse: within 2 mm '$b' % against '$a' %"
fi

# refusals
if "$BD/dhpsf-calib" --stack "$tmp/plane.csv" --out "$tmp/x.txt" --plane >"$tmp/out" 2>"$tmp/err"; then
    bad "--plane without --sigma was accepted"
else
    grep -q -- '--plane needs --sigma' "$tmp/err" && ok "--plane without --sigma: $(head -1 "$tmp/err")" || bad "no reason given"
fi
if "$BD/dhpsf-calib" --stack "$tmp/ps/stack.csv" --out "$tmp/x.txt" --sigma 1.3 >"$tmp/out" 2>"$tmp/err"; then
    bad "--sigma without --plane was accepted"
else
    grep -q -- '--sigma is for --plane' "$tmp/err" && ok "--sigma without --plane: $(head -1 "$tmp/err")" || bad "no reason given"
fi
"$SIM" scene --out "$tmp/flat" --psf twolobe --texture noise --contrast-lo 0.5 --contrast-hi 0.5 --shape steps --bands 1 \
    --z-near 1000 --z-far 1000 --size 256x256 >"$tmp/err" 2>&1
printf 'file,z_mm\nflat/coded.pgm,1000\np1000/coded.pgm,1005\n' >"$tmp/flat.csv"
if "$BD/dhpsf-calib" --stack "$tmp/flat.csv" --out "$tmp/x.txt" --plane --sigma 1.3 >"$tmp/out" 2>"$tmp/err"; then
    bad "an untextured plane was calibrated"
else
    grep -q 'no clear lobe pair in the texture' "$tmp/err" && ok "an untextured plane: $(head -1 "$tmp/err" | cut -c1-150)" ||
        bad "untextured plane: no clear reason"
fi
[ "$failed" = 0 ] && echo "all passed"
exit "$failed"
