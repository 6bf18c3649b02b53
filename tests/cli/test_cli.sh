#!/bin/sh
# The dhpsf command line on bad input: every case exits non-zero without
# crashing (status < 128) and says exactly one line on stderr; a good run
# exits 0 and writes a PFM (and PGM) of the input's size.
# Exit 77 (skipped) while $B/dhpsf does not exist.
#   B=build sh tests/cli/test_cli.sh

B=${B:-build}
here=$(cd "$(dirname "$0")" && pwd)
DATA=$here/../data
DHPSF=$B/dhpsf

if [ ! -x "$DHPSF" ]; then
    echo "SKIP: $DHPSF not built (make tools)"
    exit 77
fi
DHPSF=$(cd "$(dirname "$DHPSF")" && pwd)/$(basename "$DHPSF")

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-cli.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM

failed=0
cases=0

# pgm NAME W H: deterministic 8-bit texture (LCG), binary P5
pgm() {
    printf 'P5\n%d %d\n255\n' "$2" "$3" >"$1"
    awk -v n=$(($2 * $3)) 'BEGIN { s = 12345; for (i = 0; i < n; i++) { s = (s * 1103515245 + 12345) % 2147483648; printf "%c", 1 + int(s / 2147483648 * 254) } }' >>"$1"
}

# bad LABEL ARGS...: must fail cleanly with one line on stderr
bad() {
    label=$1
    shift
    cases=$((cases + 1))
    "$DHPSF" "$@" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    lines=$(wc -l <"$tmp/err" | tr -d ' ')
    # a last line without newline still counts as a line
    if [ -s "$tmp/err" ] && [ "$(tail -c 1 "$tmp/err" | od -An -c | tr -d ' ')" != '\n' ]; then
        lines=$((lines + 1))
    fi
    if [ "$rc" -eq 0 ] || [ "$rc" -ge 128 ] || [ "$lines" -ne 1 ]; then
        echo "FAIL $label: exit $rc, $lines stderr line(s):"
        sed 's/^/    /' "$tmp/err" | head -5
        failed=$((failed + 1))
    else
        echo "ok   $label: exit $rc: $(cat "$tmp/err")"
    fi
}

pgm "$tmp/ok.pgm" 320 256
CAL=$DATA/good_full.cal

# ------------------------------------------------------------ bad inputs
bad "missing input file" --calib "$CAL" --in "$tmp/nonexistent.pgm" --depth "$tmp/d.pfm"
printf 'P2\n4 4\n255\n1 2 3 4\n' >"$tmp/p2.pgm"
bad "wrong magic (P2 ascii)" --calib "$CAL" --in "$tmp/p2.pgm" --depth "$tmp/d.pfm"
printf 'XYZW garbage' >"$tmp/magic.pgm"
bad "wrong magic (garbage)" --calib "$CAL" --in "$tmp/magic.pgm" --depth "$tmp/d.pfm"
: >"$tmp/empty.pgm"
bad "empty file" --calib "$CAL" --in "$tmp/empty.pgm" --depth "$tmp/d.pfm"
head -c 5000 "$tmp/ok.pgm" >"$tmp/trunc.pgm"
bad "truncated PGM data" --calib "$CAL" --in "$tmp/trunc.pgm" --depth "$tmp/d.pfm"
printf 'P5\n320 256\n255\n' >"$tmp/nodata.pgm"
bad "header only" --calib "$CAL" --in "$tmp/nodata.pgm" --depth "$tmp/d.pfm"
printf 'P5\n0 0\n255\n' >"$tmp/zero.pgm"
bad "zero size" --calib "$CAL" --in "$tmp/zero.pgm" --depth "$tmp/d.pfm"
printf 'P5\n320 0\n255\n' >"$tmp/zeroh.pgm"
bad "zero height" --calib "$CAL" --in "$tmp/zeroh.pgm" --depth "$tmp/d.pfm"
printf 'P5\n99999999 99999999\n255\n' >"$tmp/huge.pgm"
bad "huge header values" --calib "$CAL" --in "$tmp/huge.pgm" --depth "$tmp/d.pfm"
printf 'P5\n99999999999999999999 2\n255\n' >"$tmp/overflow.pgm"
bad "header value overflowing int" --calib "$CAL" --in "$tmp/overflow.pgm" --depth "$tmp/d.pfm"
printf 'P5\n-5 5\n255\n' >"$tmp/neg.pgm"
bad "negative size" --calib "$CAL" --in "$tmp/neg.pgm" --depth "$tmp/d.pfm"
printf 'P5\n4 4\n0\n' >"$tmp/maxval0.pgm"
bad "maxval 0" --calib "$CAL" --in "$tmp/maxval0.pgm" --depth "$tmp/d.pfm"
printf 'P5\n4 4\n70000\n' >"$tmp/maxbig.pgm"
bad "maxval 70000" --calib "$CAL" --in "$tmp/maxbig.pgm" --depth "$tmp/d.pfm"
pgm "$tmp/small.pgm" 40 40
bad "image smaller than a tile" --calib "$CAL" --in "$tmp/small.pgm" --depth "$tmp/d.pfm"
bad "bad calibration (nan)" --calib "$DATA/bad_nan.cal" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "bad calibration (version)" --calib "$DATA/bad_version2.cal" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "bad calibration (truncated)" --calib "$DATA/bad_truncated_mid.cal" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "missing calibration file" --calib "$tmp/none.cal" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "calibration is a directory" --calib "$tmp" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "no --calib" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm"
bad "no input" --calib "$CAL" --depth "$tmp/d.pfm"
bad "unknown option" --calib "$CAL" --in "$tmp/ok.pgm" --frobnicate
bad "option missing its value" --calib "$CAL" --in "$tmp/ok.pgm" --depth
bad "bad tile value" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --tile 48
bad "non-numeric q" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --q four
bad "max-sigma 0" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --max-sigma 0
bad "max-sigma not a number" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --max-sigma wide
bad "max-sigma above 1e6" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --max-sigma 2e6
bad "--sigma with several inputs" --calib "$CAL" --sigma "$tmp/s.pfm" "$tmp/ok.pgm" "$tmp/ok.pgm"
bad "unwritable output" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/no/such/dir/d.pfm"
# the library names the rejected field (dhpsf_config_check) and the message the option
names() {
    cases=$((cases + 1))
    if grep -q -- "$2" "$tmp/err"; then echo "ok   $1 names it: $2"; else
        echo "FAIL $1: the message does not name '$2': $(cat "$tmp/err")"; failed=$((failed + 1)); fi
}
bad "annulus too wide for the tile" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --annulus 5,40
names "annulus too wide for the tile" "--annulus: annulus_hi_px must be"

# -------------------------------------------------------------- good run
cases=$((cases + 1))
"$DHPSF" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --restored "$tmp/r.pgm" >"$tmp/out" 2>"$tmp/err"
rc=$?
if [ "$rc" -ne 0 ]; then
    echo "FAIL good run: exit $rc"
    sed 's/^/    /' "$tmp/err" | head -5
    failed=$((failed + 1))
else
    # PFM: "Pf\n320 256\n<scale>\n" + 320*256 float32
    hdr=$(head -c 64 "$tmp/d.pfm" | awk 'NR <= 3' | tr '\n' ' ')
    set -- $hdr
    size=$(wc -c <"$tmp/d.pfm" | tr -d ' ')
    hlen=$(printf '%s\n%s %s\n%s\n' "$1" "$2" "$3" "$4" | wc -c | tr -d ' ')
    if [ "$1" != "Pf" ] || [ "$2" != 320 ] || [ "$3" != 256 ] || [ "$size" -ne $((hlen + 320 * 256 * 4)) ]; then
        echo "FAIL good run: depth.pfm header '$hdr', $size bytes (want Pf 320 256 and $((hlen + 320 * 256 * 4)) bytes)"
        failed=$((failed + 1))
    else
        rsize=$(wc -c <"$tmp/r.pgm" | tr -d ' ')
        rhdr=$(head -c 32 "$tmp/r.pgm" | awk 'NR <= 3' | tr '\n' ' ')
        case $rhdr in
        "P5 320 256 255 "*) echo "ok   good run: depth.pfm $size bytes, restored.pgm $rsize bytes ($rhdr)" ;;
        *)
            echo "FAIL good run: restored.pgm header '$rhdr'"
            failed=$((failed + 1))
            ;;
        esac
    fi
fi

bad "restore-q not dividing q" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --restored "$tmp/r.pgm" --restore-q 3
names "restore-q not dividing q" "--restore-q: restore_q must be in"
bad "restore-q 1" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d.pfm" --restored "$tmp/r.pgm" --restore-q 1

# ------------- --restore-q 2: the same depth, a restored image of the same size
cases=$((cases + 1))
if "$DHPSF" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/dq.pfm" --restored "$tmp/rq.pgm" --restore-q 2 \
       >/dev/null 2>"$tmp/err" &&
   cmp -s "$tmp/dq.pfm" "$tmp/d.pfm" && [ "$(wc -c <"$tmp/rq.pgm")" -eq "$(wc -c <"$tmp/r.pgm")" ] &&
   ! cmp -s "$tmp/rq.pgm" "$tmp/r.pgm"; then
    echo "ok   --restore-q 2: depth identical to the default's, restored image the same size and restored on its own grid"
else
    echo "FAIL --restore-q 2: depth differs, the restored image has another size or equals the default's, or the run failed"
    sed 's/^/    /' "$tmp/err" | head -5
    failed=$((failed + 1))
fi

# ------------------------------------------ --threads: the same bytes
cases=$((cases + 1))
if "$DHPSF" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d1.pfm" --restored "$tmp/r1.pgm" --threads 1 \
       >/dev/null 2>"$tmp/err" &&
   "$DHPSF" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d3.pfm" --restored "$tmp/r3.pgm" --threads 3 \
       >/dev/null 2>>"$tmp/err" &&
   cmp -s "$tmp/d1.pfm" "$tmp/d3.pfm" && cmp -s "$tmp/r1.pgm" "$tmp/r3.pgm" && cmp -s "$tmp/d1.pfm" "$tmp/d.pfm"; then
    echo "ok   --threads 1 and 3 (and the default) write identical depth and restored files"
else
    echo "FAIL --threads: outputs differ or a run failed"
    sed 's/^/    /' "$tmp/err" | head -5
    failed=$((failed + 1))
fi
if "$DHPSF" --calib "$CAL" --in "$tmp/ok.pgm" --depth "$tmp/d0.pfm" --threads 0 >/dev/null 2>"$tmp/err"; then
    echo "FAIL --threads 0 accepted"
    failed=$((failed + 1))
fi

echo "cli: $((cases - failed)) of $cases cases passed"
[ "$failed" -eq 0 ]
