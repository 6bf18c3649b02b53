#!/bin/sh
# dhpsf-caltool: text -> blob -> text is the identity; text and blob give the
# same C headers; the headers compile with -std=c99 -Wall -Wextra -Wpedantic
# -Werror (gcc and, if present, clang) and, compiled into tests/cli/caltool_forms.c,
# give the same calibration, lookups and processed frame as the text and the
# blob; damaged inputs fail with one line on stderr and a non-zero exit.
# Needs $B/dhpsf-caltool and $B/libdhpsf.a (make check builds both).
B=${B:-build}
TOOL=$B/dhpsf-caltool
CC=${CC:-cc}
# the compilers the headers are tried with, and flags for linking the library
# (make check-sanitize: its sanitizer runtime, gcc only; scripts/sanitize-run.sh)
CALTOOL_CCS=${CALTOOL_CCS:-"$CC clang"}
TEST_LDFLAGS=${TEST_LDFLAGS:-}
here=$(cd "$(dirname "$0")" && pwd)
root=$(dirname "$(dirname "$here")")
[ -x "$TOOL" ] && [ -f "$B/libdhpsf.a" ] || { echo "caltool_test: build $TOOL and $B/libdhpsf.a first"; exit 1; }
T=$(mktemp -d "${TMPDIR:-/tmp}/caltool.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT INT TERM
fails=0
ok() { echo "ok   $*"; }
ko() { echo "FAIL $*"; fails=$((fails + 1)); }

# One error line on stderr and the given exit status.
expect_error() {
    want=$1; shift
    "$@" >"$T/out" 2>"$T/err"
    rc=$?
    lines=$(wc -l <"$T/err")
    if [ "$rc" -eq "$want" ] && [ "$lines" -eq 1 ]; then
        ok "error ($rc): $(cat "$T/err")"
    else
        ko "expected exit $want and one line from: $*; got exit $rc, $lines lines:"; cat "$T/err"
    fi
}

# Calibrations with values that are not short decimals.
awk 'BEGIN {
    print "dhpsf-calibration 1"; print "units z_mm theta_deg p_px"; print "channels 3"
    print "sigma_px 1.27312"; print "theta_range 12.25 165.125"; print "p_range 6.4 7.61"
    print "suggest tile 128"; print "suggest q 4"; print "suggest annulus 5.44 8.7515"
    print "suggest smooth 0.95484"; print "suggest wiener_snr 33"; print "suggest conf_min 6"
    n = 31; print "samples " n
    for (i = 0; i < n; i++) {
        u = i / (n - 1); z = 940 + 120 * u + 0.3 * sin(7 * u); g = 10 + 158 * u + 1.7 * sin(3 * u)
        printf "%.7f %.7f %.7f %.7f %.7f %.7f %.7f\n", z, g - 4.1 + 0.3 * u, 6.9 + 1.1 * u, g, 6.4 + 1.21 * u, g + 4.3 - 0.2 * u, 6.0 + 1.3 * u
    }
    print "end" }' >"$T/rgb.txt"
awk 'BEGIN {
    print "dhpsf-calibration 1"; print "sigma_px 1.3"; print "theta_range 7.5 170.3"; print "p_range 6.5 7.5"
    print "samples 21"   # theta decreasing with z, no suggestions
    for (i = 0; i < 21; i++) printf "%.6f %.6f %.6f\n", 950 + 5 * i, 175 - 8.4 * i + 0.01 * sin(i), 6.5 + 0.05 * i
    print "end" }' >"$T/mono.txt"

for cal in rgb mono; do
    src=$T/$cal.txt
    if "$TOOL" convert "$src" "$T/$cal.bin" && "$TOOL" convert "$T/$cal.bin" "$T/$cal.back.txt" &&
        "$TOOL" convert "$src" "$T/$cal.norm.txt"; then
        if cmp -s "$T/$cal.back.txt" "$T/$cal.norm.txt"; then ok "$cal: text -> blob -> text = text -> text"; else ko "$cal: text differs after the blob"; fi
    else
        ko "$cal: conversion failed"
    fi
    "$TOOL" convert "$T/$cal.norm.txt" "$T/$cal.bin2" --to blob && cmp -s "$T/$cal.bin" "$T/$cal.bin2" &&
        ok "$cal: blob of the normalised text is the same bytes" || ko "$cal: blobs differ"
    # header from the text and from the blob: identical but for the source line
    "$TOOL" convert "$src" "$T/h_text.h" --name calform && "$TOOL" convert "$T/$cal.bin" "$T/h_blob.h" --name calform &&
        tail -n +2 "$T/h_text.h" >"$T/a" && tail -n +2 "$T/h_blob.h" >"$T/b" && cmp -s "$T/a" "$T/b" &&
        ok "$cal: header from text = header from blob" || ko "$cal: headers differ"
    mkdir -p "$T/inc"
    cp "$T/h_blob.h" "$T/inc/calform.h"
    "$TOOL" convert "$src" "$T/inc/calblobh.h" --to blob-header --name calblobh || ko "$cal: blob-header failed"
    ncc=0
    for cc in $CALTOOL_CCS; do
        command -v "$cc" >/dev/null 2>&1 || continue
        ncc=$((ncc + 1))
        exe=$T/forms_${cal}_$ncc
        if "$cc" -std=c99 -Wall -Wextra -Wpedantic -Werror -O2 -I"$root/include" -I"$T/inc" \
            -o "$exe" "$here/caltool_forms.c" "$B/libdhpsf.a" -lm $TEST_LDFLAGS 2>"$T/ccerr"; then
            ok "$cal: headers compile with $cc -std=c99 -Wall -Wextra -Wpedantic -Werror"
            if "$exe" "$T/$cal.norm.txt" "$T/$cal.bin"; then ok "$cal: five forms identical ($cc)"; else ko "$cal: forms differ ($cc)"; fi
        else
            ko "$cal: headers do not compile with $cc"; cat "$T/ccerr"
        fi
        [ "$cc" = clang ] && break
    done
    # the header in two translation units of one program: no clashing symbols
    printf '#include "calform.h"\n#include "calblobh.h"\nconst dhpsf_calib *other(void) { return &calform; }\n' >"$T/tu2.c"
    printf '#include "calform.h"\nconst dhpsf_calib *other(void);\nint main(void) { return other() != &calform ? 0 : 1; }\n' >"$T/tu1.c"
    if "$CC" -std=c99 -Wall -Wextra -Wpedantic -Werror -I"$root/include" -I"$T/inc" -o "$T/tu" "$T/tu1.c" "$T/tu2.c" \
        "$B/libdhpsf.a" -lm $TEST_LDFLAGS && "$T/tu"; then ok "$cal: header usable from two files"; else ko "$cal: header in two files"; fi
done

# A negative zero survives text -> text bit for bit (docs/calibration.md), in
# the table and in the suggestions. KNOWN FAILURE (issue 20 #12): the core's
# writer (src/calib.c, dhpsf_calib_format) leaves out a suggestion that is
# not > 0, so "suggest wiener_snr -0" reads back as +0; reported, not counted,
# until the core is fixed (then this passes; make it a ko).
sed -e 's/^suggest wiener_snr 33$/suggest wiener_snr -0/' -e 's/^suggest smooth .*/suggest smooth -0/' \
    -e 's/^suggest conf_min 6$/suggest conf_min -0/' "$T/rgb.txt" >"$T/negz.txt"
printf 'dhpsf-calibration 1\nsigma_px 1.25\ntheta_range -80 -0\np_range 6 7\nsamples 2\n950 -80 6\n1050 -0 7\nend\n' \
    >"$T/negz_table.txt"
for f in negz_table negz; do
    if "$TOOL" convert "$T/$f.txt" "$T/$f.bin" && "$TOOL" convert "$T/$f.txt" "$T/$f.back.txt" &&
        "$TOOL" convert "$T/$f.back.txt" "$T/$f.back.bin" && cmp -s "$T/$f.bin" "$T/$f.back.bin"; then
        ok "$f: -0 survives text -> text bit for bit"
    else
        ko "$f: -0 does not survive text -> text"
    fi
done

"$TOOL" info "$T/rgb.bin" >"$T/info" && grep -q '^channels   3' "$T/info" && grep -q 'CRC-32 0x[0-9a-f]\{8\} (verified)' "$T/info" &&
    ok "info: $(grep '^form' "$T/info")" || { ko "info output"; cat "$T/info"; }
"$TOOL" --check "$T/rgb.bin" "$T/mono.txt" >"$T/out" && [ "$(wc -l <"$T/out")" -eq 2 ] && ok "--check: valid files pass" || ko "--check"

# damage
size=$(wc -c <"$T/rgb.bin")
head -c $((size - 1)) "$T/rgb.bin" >"$T/short.bin"
expect_error 1 "$TOOL" --check "$T/short.bin"
head -c 40 "$T/rgb.bin" >"$T/short2.bin"
expect_error 1 "$TOOL" info "$T/short2.bin"
cp "$T/rgb.bin" "$T/flip.bin"
printf '\001' | dd of="$T/flip.bin" bs=1 seek=300 conv=notrunc 2>/dev/null
expect_error 1 "$TOOL" --check "$T/flip.bin"
grep -q CRC "$T/err" || ko "a flipped byte should be reported as a CRC mismatch"
# bytes after the blob's end (flash padding) are ignored, as by the library
# (docs/calibration-blob.md): --check, info and convert accept the blob and
# say how many there are
cat "$T/rgb.bin" "$T/rgb.bin" >"$T/long.bin"
head -c 4096 /dev/zero | tr '\000' '\377' >"$T/ff"
cat "$T/rgb.bin" "$T/ff" >"$T/padded.bin"
if "$TOOL" --check "$T/long.bin" "$T/padded.bin" >"$T/out" 2>"$T/err" &&
    grep -q "long.bin: ok (blob, 31 samples, 3 channels; $size bytes after the blob's end, ignored)" "$T/out" &&
    grep -q "padded.bin: ok (blob, 31 samples, 3 channels; 4096 bytes after the blob's end, ignored)" "$T/out" &&
    "$TOOL" info "$T/padded.bin" >"$T/info" 2>>"$T/err" && grep -q "4096 bytes of padding after it (ignored)" "$T/info" &&
    "$TOOL" convert "$T/padded.bin" "$T/unpadded.bin" 2>>"$T/err" && cmp -s "$T/unpadded.bin" "$T/rgb.bin" &&
    "$TOOL" convert "$T/long.bin" "$T/x.txt" 2>>"$T/err" && cmp -s "$T/x.txt" "$T/rgb.norm.txt"; then
    ok "a blob with trailing bytes: accepted like the library ($(grep padded "$T/out"))"
else
    ko "a blob with trailing bytes must be accepted, the count noted:"; cat "$T/out" "$T/err"
fi
sed 's/^samples 31$/samples 32/' "$T/rgb.txt" >"$T/bad.txt"
expect_error 1 "$TOOL" convert "$T/bad.txt" "$T/x.bin"
[ -e "$T/x.bin" ] && ko "no output file may be left after an error"
expect_error 1 "$TOOL" convert "$T/inc/calform.h" "$T/x.bin"
expect_error 1 "$TOOL" convert "$T/missing.txt" "$T/x.bin"
expect_error 2 "$TOOL" convert "$T/rgb.txt" "$T/x.unknown"
expect_error 2 "$TOOL" convert "$T/rgb.txt" "$T/x.h" --name 9lives
expect_error 2 "$TOOL" frobnicate
expect_error 1 "$TOOL" convert "$T/rgb.txt" "$T/no/such/dir/x.bin"

# Generated headers compile whatever the names: a C keyword, a reserved name
# or one of the library's or <stdint.h>'s as --name is refused; as OUT's base
# name it gets the prefix cal_; a source path holding comment delimiters is
# escaped in the header's comment.
for n in int while _Bool __x _abc _ size_t uint8_t INT8_MAX dhpsf dhpsf_calib DHPSF_X main printf exit errno \
    stdin EOF inline restrict; do
    expect_error 2 "$TOOL" convert "$T/mono.txt" "$T/x.h" --name $n
done
odd="$T/odd/a*/*b"
mkdir -p "$odd" "$T/gen"
cp "$T/mono.txt" "$odd/x.txt"
# a name from a file starting with a digit or "_" gets the letter prefix
# cal_ (never a leading "_"); main.h is no function's name
for out in int _Bool dhpsf size_t main 1x _abc __x; do
    want=cal_$(echo "$out" | sed 's/^_*//')
    for form in header blob-header; do
        if [ $form = header ]; then
            use="const dhpsf_calib *use(void) { return &$want; }"
        else
            use="dhpsf_err use(dhpsf_calib_buf *b) { return ${want}_load(b); }"
        fi
        rm -f "$T/gen/$out.h"
        printf '#include "%s.h"\n%s\n' "$out" "$use" >"$T/gen/tu.c"
        if "$TOOL" convert "$odd/x.txt" "$T/gen/$out.h" --to $form 2>"$T/err" &&
            "$CC" -std=c99 -Wall -Wextra -Wpedantic -Werror -I"$root/include" -I"$T/gen" -c "$T/gen/tu.c" \
                -o "$T/gen/tu.o" 2>>"$T/err"; then
            ok "$form for OUT $out.h from a path with '*/' and '/*': compiles, named $want"
        else
            ko "$form for OUT $out.h from '$odd/x.txt' does not compile:"
            head -5 "$T/err"
        fi
    done
done

echo
if [ "$fails" -eq 0 ]; then echo "caltool_test: all passed"; exit 0; fi
echo "caltool_test: $fails failed"
exit 1
