#!/bin/sh
# A vendor's build, end to end (issue #11): a fresh clone of this repository
# on a PATH without apt-get, apt or dpkg; `make lib` with a KissFFT tree
# (KISSFFT_DIR) and nothing else; the SONAME; the exported-symbol test;
# header changes rebuilding what includes them; `make install-lib` into a
# DESTDIR; a program linked through `pkg-config` (shared) and
# `pkg-config --static` (static) that reads a calibration under de_DE.UTF-8.
# Needs git, pkg-config, the de_DE.UTF-8 locale (make deps) and a KissFFT
# tree in build/kissfft (make deps).
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
kiss=$root/build/kissfft
say() { echo "test_vendor: $*"; }
fail() { say "FAIL: $*"; exit 1; }
[ -f "$kiss/kiss_fft.c" ] || fail "no KissFFT tree in $kiss (make deps fetches it)"
for t in git pkg-config; do command -v $t >/dev/null 2>&1 || fail "$t not installed (make deps)"; done
locale -a 2>/dev/null | grep -qix 'de_DE.utf-\{0,1\}8' || fail "no de_DE.UTF-8 locale (make deps generates it)"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-vendor.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM

# the clone first (git may be needed), then a PATH without the package tools
git clone -q "$root" "$tmp/src" || fail "git clone"
mkdir "$tmp/bin"
for d in /usr/local/bin /usr/bin /bin; do
  for f in "$d"/*; do
    n=$(basename "$f")
    case $n in apt | apt-* | dpkg | dpkg-* | aptitude) continue ;; esac
    [ -e "$tmp/bin/$n" ] || ln -s "$f" "$tmp/bin/$n"
  done
done
PATH=$tmp/bin
export PATH
for t in apt-get apt dpkg dpkg-query; do command -v $t >/dev/null 2>&1 && fail "$t still on PATH"; done
cd "$tmp/src" || exit 1

make --no-print-directory -j2 lib KISSFFT_DIR="$kiss" LIBCAMERA=0 >"$tmp/lib.log" 2>&1 || {
  tail -20 "$tmp/lib.log"; fail "make lib KISSFFT_DIR=... failed without apt"; }
say "make lib KISSFFT_DIR=$kiss: ok without apt-get/dpkg on PATH"
grep -E 'apt-get|dpkg|deps:' "$tmp/lib.log" && fail "make lib mentioned the package tools"
readelf -d build/libdhpsf.so | grep SONAME | sed 's/^ */test_vendor: readelf -d: /'
for f in build/libdhpsf.so*; do if [ -L "$f" ]; then say "  $f -> $(readlink "$f")"; else say "  $f"; fi; done
B=build sh tests/platform/test_abi.sh || fail "exported-symbol test"

# header dependencies: touching a public header rebuilds what includes it
for h in include/dhpsf/calib_blob.h include/dhpsf/pixfmt.h; do
  touch "$h"
  obj=$(basename "$h" .h)
  make -n lib KISSFFT_DIR="$kiss" LIBCAMERA=0 2>/dev/null | grep -q "src/$obj.c" || fail "touching $h does not rebuild src/$obj.c"
  make --no-print-directory lib KISSFFT_DIR="$kiss" LIBCAMERA=0 >/dev/null 2>&1 || fail "rebuild after touching $h"
done
say "touching calib_blob.h / pixfmt.h rebuilds calib_blob.o / pixfmt.o"

# a tree that is not the pinned KissFFT is refused with a clear message
cp -r "$kiss" "$tmp/kiss2" && echo '/* patched */' >>"$tmp/kiss2/kiss_fft.c"
if make --no-print-directory lib B=build/k2 KISSFFT_DIR="$tmp/kiss2" LIBCAMERA=0 >"$tmp/k2.log" 2>&1; then
  fail "a modified KissFFT tree was accepted"
fi
grep -q "kiss_fft.c differs" "$tmp/k2.log" || { cat "$tmp/k2.log"; fail "no clear message for a modified KissFFT"; }
say "a modified KissFFT tree is refused: $(grep -m1 'is not the pinned' "$tmp/k2.log")"

# install, then build a program the way a vendor would
dest=$tmp/dest
make --no-print-directory install-lib DESTDIR="$dest" PREFIX=/opt/dhpsf KISSFFT_DIR="$kiss" LIBCAMERA=0 \
  >"$tmp/install.log" 2>&1 || { tail -20 "$tmp/install.log"; fail "make install-lib DESTDIR=..."; }
( cd "$dest" && find . -type f -o -type l | sort | sed 's/^/test_vendor:   installed /' )
# the core's headers only: capture.h and threads.h come with their libraries
hdrs=$(cd "$dest/opt/dhpsf/include/dhpsf" && ls | sort | paste -sd' ')
[ "$hdrs" = "calib_blob.h dhpsf.h pixfmt.h" ] || fail "install-lib installed the headers '$hdrs'"
say "install-lib installs the core's headers only: $hdrs"
export PKG_CONFIG_SYSROOT_DIR="$dest" PKG_CONFIG_LIBDIR="$dest/opt/dhpsf/lib/pkgconfig"
say "pkg-config --modversion dhpsf: $(pkg-config --modversion dhpsf)"
say "pkg-config --static --cflags --libs dhpsf: $(pkg-config --static --cflags --libs dhpsf)"
pkg-config --cflags dhpsf | grep -q -- '-DDHPSF_ARITH_BUILD=0' || fail "dhpsf.pc does not say the float build's arithmetic"
[ "$(pkg-config --modversion dhpsf)" = "$(sed -n 's/^#define DHPSF_VERSION_\(MAJOR\|MINOR\|PATCH\) //p' include/dhpsf/dhpsf.h | paste -sd.)" ] ||
  fail "pkg-config version differs from the header"
cc -std=c99 -Wall -Wextra -Werror $(pkg-config --cflags dhpsf) -o "$tmp/consumer-shared" \
  tests/platform/vendor_consumer.c $(pkg-config --libs dhpsf) -Wl,-rpath,"$dest/opt/dhpsf/lib" || fail "shared link"
cc -std=c99 -Wall -Wextra -Werror -static $(pkg-config --cflags dhpsf) -o "$tmp/consumer-static" \
  tests/platform/vendor_consumer.c $(pkg-config --static --libs dhpsf) 2>"$tmp/static.log" || {
  cat "$tmp/static.log"; fail "static link with pkg-config --static"; }
readelf -d "$tmp/consumer-shared" | grep -q 'NEEDED.*libdhpsf.so.0' || fail "the shared program does not need the SONAME"
for kind in shared static; do
  out=$(LC_ALL=de_DE.UTF-8 "$tmp/consumer-$kind" tests/data/good.cal) || { echo "$out"; fail "$kind program under de_DE"; }
  echo "$out" | sed "s/^/test_vendor: $kind, LC_ALL=de_DE.UTF-8: /"
  # the program's own printf shows the comma; the library read and wrote points
  echo "$out" | grep -q 'sigma 1,30094 px' || fail "$kind: the program did not run in a comma locale"
  echo "$out" | grep -q '^written back: sigma_px 1.30094337$' || fail "$kind: unexpected output"
done
say "ok"
