#!/bin/sh
# dhpsf-calib's stack CSV (file,z_mm) as users write it, from the simulator's
# stack: a UTF-8 byte order mark, '#' comments, blank lines, CRLF ends and
# spaces around fields give the same calibration as the plain file; a bad
# header, a bad distance, an empty file name and an empty file are refused
# with the file, the line number and the reason.
#   B=build sh tests/cli/test_calib_csv.sh
B=${B:-build}
for t in dhpsf-sim dhpsf-calib; do
    [ -x "$B/$t" ] || { echo "SKIP: $B/$t not built"; exit 77; }
done
BD=$(cd "$B" && pwd)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-csv.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
. "$(dirname "$0")/../support/shelltest.sh"
psf=
if "$BD/dhpsf-sim" --help 2>&1 | grep -q twolobe; then psf="--psf twolobe"; fi
# shellcheck disable=SC2086
"$BD/dhpsf-sim" stack --out "$tmp/stack" $psf >"$tmp/err" 2>&1 || { cat "$tmp/err"; echo "FAIL: no stack"; exit 1; }
S=$tmp/stack/stack.csv
calib() { "$BD/dhpsf-calib" --stack "$1" --out "$2" >"$tmp/out" 2>"$tmp/err"; }
calib "$S" "$tmp/plain.txt" || { cat "$tmp/err"; echo "FAIL: dhpsf-calib on the plain stack"; exit 1; }
rows=$(($(wc -l <"$S") - 1))
[ "$rows" -ge 2 ] || { echo "FAIL: the stack has $rows rows"; exit 1; }

# the same rows, decorated
{
    printf '\357\273\277file , z_mm\r\n# a comment\r\n\r\n'
    tail -n +2 "$S" | sed 's/,/ ,  /; s/$/\r/'
    printf '   \n# the end\n'
} >"$tmp/stack/decorated.csv"
if calib "$tmp/stack/decorated.csv" "$tmp/decorated.txt" && cmp -s "$tmp/plain.txt" "$tmp/decorated.txt"; then
    ok "BOM, comments, blank lines, CRLF and spaces: the plain file's calibration"
else
    [ -f "$tmp/decorated.txt" ] && diff "$tmp/plain.txt" "$tmp/decorated.txt" >>"$tmp/err"
    bad "BOM, comments, blank lines, CRLF and spaces"
fi

# refuse CASE FILE TEXT: exit 1, stderr names TEXT, no calibration written
refuse() {
    rm -f "$tmp/x.txt"
    calib "$2" "$tmp/x.txt"
    rc=$?
    if [ $rc -eq 1 ] && grep -q -- "$3" "$tmp/err" && [ ! -e "$tmp/x.txt" ]; then ok "$1: $(head -n 1 "$tmp/err")"
    else echo "exit $rc" >>"$tmp/err"; bad "$1: want exit 1 and '$3'"; fi
}
second=$(sed -n 2p "$S")
{ echo "# header below"; echo "name,z"; echo "$second"; } >"$tmp/stack/h.csv"
refuse "bad header" "$tmp/stack/h.csv" "h.csv:2: header must be 'file,z_mm'"
{ echo "file,z_mm"; echo "$second"; echo "${second%%,*},-3"; } >"$tmp/stack/z.csv"
refuse "negative distance" "$tmp/stack/z.csv" "z.csv:3: z_mm '-3' is not a distance"
{ echo "file,z_mm"; echo ""; echo "$second"; echo " ,1000"; } >"$tmp/stack/f.csv"
refuse "empty file name" "$tmp/stack/f.csv" "f.csv:4: empty file name"
printf '\357\273\277# nothing\n\n' >"$tmp/stack/e.csv"
refuse "only a BOM and a comment" "$tmp/stack/e.csv" "e.csv: empty (expected the header 'file,z_mm')"

[ "$failed" -eq 0 ] || { echo "$failed failed"; exit 1; }
echo "all passed"
