#!/bin/sh
# Object periodicities must not pass for the lobe pair (issue #9): frames that
# hold only a periodic pattern — no double-helix PSF at all — get no depth.
# Before the locus search and the rival-margin confidence, a 1-px
# checkerboard got 100 % valid depth with p = 5.3 px, outside the table.
#  - 1-px and 8-px checkerboards (the second is JPEG's block lattice),
#    vertical and horizontal 3-px gratings, a diagonal 5-px grating:
#    at most 4 % of the tiles valid, for each;
#  - the control: the simulated coded scene of the same calibration gets a
#    depth on at least half of its tiles (the gate is not simply shut).
# Since issue 18 the confidence is the locus peak's margin over a second
# place on the locus (a second depth), and an off-locus lag above the locus
# peak makes the tile ambiguous: these frames have no lobe pair, so every
# locus peak they give is an object period, and each stays rejected.
# Exit 77 while the tools are not built.
#   B=build sh tests/cli/test_periodic.sh

B=${B:-build}
for t in dhpsf dhpsf-sim dhpsf-calib; do
    if [ ! -e "$B/$t" ]; then
        echo "SKIP: $B/$t not built"
        exit 77
    fi
done
BD=$(cd "$B" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-periodic.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
. "$(dirname "$0")/../support/shelltest.sh"

W=512
H=512
sim_scene "$BD" "$tmp" $W $H || exit 1

# pattern NAME EXPR: an 8-bit PGM whose sample at (x, y) is 20 + 200 * EXPR (0 or 1)
pattern() {
    awk -v w=$W -v h=$H -v name="$1" 'BEGIN {
        printf "P5\n%d %d\n255\n", w, h
        for (y = 0; y < h; y++)
            for (x = 0; x < w; x++) {
                if (name == "checker1") b = (x + y) % 2
                else if (name == "checker8") b = (int(x / 8) + int(y / 8)) % 2
                else if (name == "grating3v") b = int(x / 3) % 2
                else if (name == "grating3h") b = int(y / 3) % 2
                else b = int((x + y) / 5) % 2
                printf "%c", 20 + 200 * b
            }
    }' >"$tmp/$1.pgm"
}

# valid_share FRAME: "valid tiles" of dhpsf --tiles (column 7, valid), in percent
valid_share() {
    "$BD/dhpsf" --calib "$tmp/cal.txt" --in "$1" --tiles "$tmp/tiles.csv" >/dev/null 2>"$tmp/err" || return 1
    awk -F, 'NR > 1 { n++; v += $7 } END { if (n == 0) exit 1; printf "%d %d\n", v * 100 / n, n }' "$tmp/tiles.csv"
}

for p in checker1 checker8 grating3v grating3h grating5d; do
    LC_ALL=C pattern $p
    if r=$(valid_share "$tmp/$p.pgm"); then
        set -- $r
        if [ "$1" -le 4 ]; then ok "$p: $1 % of $2 tiles valid"; else bad "$p: $1 % of $2 tiles valid (an object periodicity passed for the lobe pair)"; fi
    else
        bad "$p: dhpsf failed"
    fi
done

if r=$(valid_share "$tmp/scene/coded.pgm"); then
    set -- $r
    if [ "$1" -ge 50 ]; then ok "control, the coded scene: $1 % of $2 tiles valid"; else bad "control, the coded scene: only $1 % of $2 tiles valid"; fi
else
    bad "control: dhpsf failed"
fi

[ $failed -eq 0 ] && echo "all passed" || echo "$failed failed"
[ $failed -eq 0 ]
