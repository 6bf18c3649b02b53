#!/bin/sh
# Every file a tool writes is complete or absent (tools/common/outfile.h):
#  - on a full disk each tool fails with one line naming the file and the
#    reason, leaves no new file (no partial output, no temporary) and leaves
#    a file that was there unchanged;
#  - a character device or a symlink as the output is never removed;
#  - a symlink to a regular file is followed (the link stays, its file is
#    replaced); a link to nothing is refused;
#  - new files get the permissions fopen would give; nothing is left behind
#    by a successful run; --out-dir creates missing parents.
# The full disk is a small tmpfs when one can be mounted (root), else the
# LD_PRELOAD shim $B/tests/failwrite.so (also with OUTPUTS_NO_MOUNT=1).
#   B=build sh tests/cli/test_outputs.sh

B=${B:-build}
here=$(cd "$(dirname "$0")" && pwd)
DATA=$here/../data
. "$(dirname "$0")/../support/built.sh"
need_built "$B" dhpsf dhpsf-calib dhpsf-caltool dhpsf-sim dhpsf-stream || exit 77
DHPSF=$(abs "$B/dhpsf")
CALIB=$(abs "$B/dhpsf-calib")
CALTOOL=$(abs "$B/dhpsf-caltool")
SIM=$(abs "$B/dhpsf-sim")
STREAM=$(abs "$B/dhpsf-stream")
FAKE=$(abs "$B/tests/fakev4l2.so")
SHIM=$(abs "$B/tests/failwrite.so")

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-outputs.XXXXXX") || exit 1
tmp=$(cd "$tmp" && pwd -P)
full=$tmp/full
mkdir "$full"
mounted=0
cleanup() {
    [ $mounted = 1 ] && umount "$full" 2>/dev/null
    rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 1' INT TERM

failed=0
cases=0
ok() { echo "ok   $1"; }
ko() {
    echo "FAIL $1"
    [ -s "$tmp/err" ] && sed 's/^/     | /' "$tmp/err" | head -5
    failed=$((failed + 1))
}

# ------------------------------------------------------------ inputs
umask 022
"$SIM" stack --out "$tmp/stack" --psf twolobe --step 10 --frames 2 --size 64 >"$tmp/log" 2>&1 &&
    "$CALIB" --stack "$tmp/stack/stack.csv" --out "$tmp/cal.txt" >>"$tmp/log" 2>&1 &&
    "$SIM" scene --out "$tmp/scene" --size 320x256 --psf twolobe >>"$tmp/log" 2>&1 || {
    cat "$tmp/log"
    echo "FAIL: could not simulate the inputs"
    exit 1
}
IMG=$tmp/scene/coded.pgm
CAL=$tmp/cal.txt

# ------------------------------------------------------- the full disk
printf 'OLD\n' >"$tmp/old"
if [ "${OUTPUTS_NO_MOUNT:-0}" != 1 ] && mount -t tmpfs -o size=256k,mode=0755 tmpfs "$full" 2>/dev/null; then
    mounted=1
    for f in keep.pfm keep.bin keep.txt; do cp "$tmp/old" "$full/$f"; done
    mkdir "$full/frames" "$full/scene"
    # every block taken (dd stops with ENOSPC)
    dd if=/dev/zero of="$full/.fill" bs=4096 2>/dev/null
    how="a full 256 KiB tmpfs"
    pre=
    shim=
else
    for f in keep.pfm keep.bin keep.txt; do cp "$tmp/old" "$full/$f"; done
    mkdir "$full/frames" "$full/scene"
    how="the failwrite.so shim (no tmpfs could be mounted)"
    pre="LD_PRELOAD=$SHIM FAILWRITE_DIR=$full"
    shim=$SHIM
fi
echo "full disk: $how"

# listing of the full disk's files, for "nothing new"
listing() { (cd "$full" && find . -path ./.fill -prune -o -print | LC_ALL=C sort); }
listing >"$tmp/before"

# full LABEL PATH CMD...: CMD must fail (exit 1..127) with one stderr line
# naming PATH and the reason; the full disk must hold what it held.
full() {
    label=$1
    path=$2
    shift 2
    cases=$((cases + 1))
    # shellcheck disable=SC2086
    env $pre "$@" >"$tmp/out" 2>"$tmp/all"
    rc=$?
    # (dhpsf-stream names the camera it opened first)
    grep -v '^dhpsf-stream: /dev/video0: ' "$tmp/all" >"$tmp/err"
    lines=$(grep -c '' "$tmp/err")
    listing >"$tmp/after"
    if [ $rc -eq 0 ] || [ $rc -ge 128 ]; then
        ko "$label: exit $rc (want a clean failure)"
    elif [ "$lines" -ne 1 ]; then
        ko "$label: $lines stderr lines (want 1)"
    elif ! grep -qF "$path" "$tmp/err" || ! grep -q 'No space left on device' "$tmp/err"; then
        ko "$label: the line does not name $path and the reason"
    elif ! cmp -s "$tmp/before" "$tmp/after"; then
        ko "$label: the disk changed: $(diff "$tmp/before" "$tmp/after" | grep '^[<>]' | tr '\n' ' ')"
    elif ! cmp -s "$tmp/old" "$full/keep.pfm" || ! cmp -s "$tmp/old" "$full/keep.bin" ||
        ! cmp -s "$tmp/old" "$full/keep.txt"; then
        ko "$label: an existing file was changed"
    else
        ok "$label: $(cat "$tmp/err")"
    fi
}

full "dhpsf --depth (new file)" "$full/depth.pfm" "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$full/depth.pfm"
full "dhpsf --depth (existing file)" "$full/keep.pfm" "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$full/keep.pfm"
full "dhpsf --restored" "$full/r.pgm" "$DHPSF" --calib "$CAL" --in "$IMG" --restored "$full/r.pgm"
full "dhpsf --depth-png" "$full/d.png" "$DHPSF" --calib "$CAL" --in "$IMG" --depth-png "$full/d.png"
full "dhpsf --tiles" "$full/t.csv" "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/d.pfm" --tiles "$full/t.csv"
full "dhpsf-calib --out" "$full/cal.txt" "$CALIB" --stack "$tmp/stack/stack.csv" --out "$full/cal.txt"
full "dhpsf-calib --out (existing file)" "$full/keep.txt" "$CALIB" --stack "$tmp/stack/stack.csv" --out "$full/keep.txt"
full "dhpsf-caltool convert --to blob" "$full/c.bin" "$CALTOOL" convert "$CAL" "$full/c.bin" --to blob
full "dhpsf-caltool convert (existing file)" "$full/keep.bin" "$CALTOOL" convert "$CAL" "$full/keep.bin" --to blob
full "dhpsf-caltool convert --to header" "$full/c.h" "$CALTOOL" convert "$CAL" "$full/c.h"
full "dhpsf-sim png" "$full/p.png" "$SIM" png "$IMG" "$full/p.png"
full "dhpsf-sim scene" "$full/scene" "$SIM" scene --out "$full/scene" --size 64x64 --psf twolobe
if [ -f "$FAKE" ]; then
    full "dhpsf-stream --out" "$full/frames/frame_000000.depth.pfm" env LD_PRELOAD="$FAKE $shim" FAKEV4L2_IMAGE="$IMG" \
        "$STREAM" --device /dev/video0 --calib "$CAL" --quiet --frames 2 --out "$full/frames"
    full "dhpsf-stream --z16" "$full/z.z16" env LD_PRELOAD="$FAKE $shim" FAKEV4L2_IMAGE="$IMG" \
        "$STREAM" --device /dev/video0 --calib "$CAL" --quiet --frames 2 --z16 "$full/z.z16"
else
    echo "(dhpsf-stream cases need $FAKE: make $B/tests/fakev4l2.so)"
fi
pre=

# ---------------------------------------------- devices and symbolic links
# nothing but a regular file the tool created may be removed
node_case() {
    label=$1
    target=$2
    kind=$3
    shift 3
    cases=$((cases + 1))
    "$@" >"$tmp/out" 2>"$tmp/err"
    rc=$?
    if [ $rc -eq 0 ] || [ $rc -ge 128 ]; then
        ko "$label: exit $rc (want a clean failure)"
    elif [ "$(grep -c '' "$tmp/err")" -ne 1 ] || ! grep -qF "$target" "$tmp/err" ||
        ! grep -q 'No space left on device' "$tmp/err"; then
        ko "$label: want one line naming $target and the reason"
    elif [ "$kind" = link ] && [ ! -L "$target" ]; then
        ko "$label: the symbolic link is gone"
    elif [ "$kind" = char ] && [ ! -c "$target" ]; then
        ko "$label: the device node is gone"
    else
        ok "$label: $(cat "$tmp/err")"
    fi
}
ln -s /dev/full "$tmp/link.bin"
node_case "caltool to a symlink to /dev/full" "$tmp/link.bin" link "$CALTOOL" convert "$CAL" "$tmp/link.bin" --to blob
ln -s /dev/full "$tmp/link.csv"
node_case "dhpsf --tiles to a symlink to /dev/full" "$tmp/link.csv" link \
    "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/d.pfm" --tiles "$tmp/link.csv"
ln -s /dev/full "$tmp/link.pfm"
node_case "dhpsf --depth to a symlink to /dev/full" "$tmp/link.pfm" link \
    "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/link.pfm"
if mknod "$tmp/fullnode" c 1 7 2>/dev/null; then
    node_case "caltool to a character device (full)" "$tmp/fullnode" char \
        "$CALTOOL" convert "$CAL" "$tmp/fullnode" --to blob
    node_case "dhpsf-calib to a character device (full)" "$tmp/fullnode" char \
        "$CALIB" --stack "$tmp/stack/stack.csv" --out "$tmp/fullnode"
else
    echo "(no mknod here: the device-node cases use /dev/full through symlinks only)"
fi

# /dev/null is written in place and stays
cases=$((cases + 1))
if "$CALTOOL" convert "$CAL" /dev/null --to blob 2>"$tmp/err" && [ -c /dev/null ]; then
    ok "caltool to /dev/null: written in place"
else
    ko "caltool to /dev/null"
fi

# a symlink to a regular file: the file is replaced, the link stays
cases=$((cases + 1))
printf 'OLD\n' >"$tmp/real.pfm"
ln -s real.pfm "$tmp/ln.pfm"
if "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/ln.pfm" >/dev/null 2>"$tmp/err" && [ -L "$tmp/ln.pfm" ] &&
    [ "$(head -c 2 "$tmp/real.pfm")" = Pf ]; then
    ok "a symlink to a file: the file replaced, the link kept"
else
    ko "a symlink to a file"
fi

# a symlink to nothing is refused, and stays
cases=$((cases + 1))
ln -s "$tmp/nowhere/x.bin" "$tmp/dangling.bin"
if ! "$CALTOOL" convert "$CAL" "$tmp/dangling.bin" --to blob 2>"$tmp/err" && [ -L "$tmp/dangling.bin" ] &&
    grep -qF "$tmp/dangling.bin" "$tmp/err"; then
    ok "a dangling symlink: $(cat "$tmp/err")"
else
    ko "a dangling symlink"
fi

# ------------------------------------------------------ successful writes
cases=$((cases + 1))
mkdir "$tmp/good"
if "$DHPSF" --calib "$CAL" --in "$IMG" --depth "$tmp/good/d.pfm" --restored "$tmp/good/r.pgm" \
    --depth-png "$tmp/good/d.png" --tiles "$tmp/good/t.csv" >/dev/null 2>"$tmp/err" &&
    "$CALTOOL" convert "$CAL" "$tmp/good/c.h" 2>>"$tmp/err" &&
    [ "$(find "$tmp/good" -name '.*' -type f | wc -l)" -eq 0 ] &&
    [ "$(stat -c %a "$tmp/good/d.pfm")" = 644 ] && [ "$(stat -c %a "$tmp/good/c.h")" = 644 ]; then
    ok "successful writes: no temporaries left, mode 644 under umask 022"
else
    ls -la "$tmp/good" >>"$tmp/err"
    ko "successful writes"
fi

cases=$((cases + 1))
if "$DHPSF" --calib "$CAL" --out-dir "$tmp/a/b/c" "$IMG" >/dev/null 2>"$tmp/err" &&
    [ -f "$tmp/a/b/c/coded.depth.pfm" ]; then
    ok "--out-dir a/b/c: the parents are created"
else
    ko "--out-dir a/b/c"
fi

# a directory whose frame names are too long for a path (PATH_MAX): the
# reason, not an empty message
cases=$((cases + 1))
long=$tmp
while [ ${#long} -lt 3880 ]; do long=$long/$(printf '%0200d' 0); done
long=$long/$(printf "%0$((4085 - ${#long} - 1))d" 0)
mkdir -p "$long"
if [ -f "$FAKE" ]; then
    env LD_PRELOAD="$FAKE" FAKEV4L2_IMAGE="$IMG" "$STREAM" --device /dev/video0 --calib "$CAL" --quiet \
        --frames 1 --out "$long" >/dev/null 2>"$tmp/all"
    rc=$?
    grep -v '^dhpsf-stream: /dev/video0: ' "$tmp/all" >"$tmp/err"
    if [ $rc -ne 0 ] && [ $rc -lt 128 ] && [ "$(grep -c '' "$tmp/err")" -eq 1 ] &&
        grep -q 'File name too long' "$tmp/err"; then
        ok "dhpsf-stream --out with a too-long name: $(cut -c1-60 "$tmp/err")..."
    else
        ko "dhpsf-stream --out with a too-long name (exit $rc)"
    fi
fi

echo "$((cases - failed)) of $cases cases passed"
[ $failed -eq 0 ]
