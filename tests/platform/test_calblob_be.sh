#!/bin/sh
# The calibration blob on a big-endian host: tests/platform/calblob_be.c built for
# s390x and run under qemu-user (and natively, as the control). Installs the
# cross compiler through scripts/deps.sh when root; skipped (77) when it or
# qemu-s390x cannot be had.
B=${B:-build}
root=$(cd "$(dirname "$0")/../.." && pwd)
TOOL=$B/dhpsf-caltool
CC=${CC:-cc}
XCC=s390x-linux-gnu-gcc
[ -x "$TOOL" ] || { echo "calblob_be_test: build $TOOL first"; exit 1; }
if ! command -v $XCC >/dev/null 2>&1 || ! command -v qemu-s390x >/dev/null 2>&1; then
    sh "$root/scripts/deps.sh" gcc-s390x-linux-gnu libc6-dev-s390x-cross qemu-user >/dev/null 2>&1 || true
fi
command -v $XCC >/dev/null 2>&1 && command -v qemu-s390x >/dev/null 2>&1 ||
    { echo "calblob_be_test: no $XCC or qemu-s390x; skipped"; exit 77; }
T=$(mktemp -d "${TMPDIR:-/tmp}/calblobbe.XXXXXX") || exit 1
trap 'rm -rf "$T"' EXIT INT TERM
SRC="$root/src/calib.c $root/src/calib_blob.c $root/src/numtext.c $root/src/errors.c"
FLAGS="-std=c99 -O2 -Wall -Wextra -Werror -I$root/include -I$root/src"
$XCC $FLAGS -static -o "$T/be" "$root/tests/platform/calblob_be.c" $SRC -lm || exit 1
$CC $FLAGS -o "$T/le" "$root/tests/platform/calblob_be.c" $SRC -lm || exit 1
fails=0
for f in "$root"/fuzz/corpus/text/*.txt; do
    name=$(basename "$f" .txt)
    "$TOOL" convert "$f" "$T/$name.bin" || exit 1
    "$T/le" "$f" "$T/$name.bin" || fails=$((fails + 1))
    qemu-s390x "$T/be" "$f" "$T/$name.bin" || fails=$((fails + 1))
done
[ "$fails" -eq 0 ] && echo "calblob_be_test: all passed" && exit 0
echo "calblob_be_test: $fails failed"
exit 1
