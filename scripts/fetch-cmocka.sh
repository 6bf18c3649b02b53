#!/bin/sh
# Fetch CMocka's source from Debian's source package into $1 (default
# build/cmocka-src), for `make check-cross`: the cross test binaries link a
# CMocka built for the target from the same version the host's
# libcmocka-dev has, without adding foreign dpkg architectures to the machine.
# Third-party code: built into build/, never committed. If the machine has no
# deb-src entry, one is derived from the existing apt sources (as
# scripts/fetch-kissfft.sh does).
set -eu
dest=${1:-build/cmocka-src}
if [ -f "$dest/src/cmocka.c" ]; then exit 0; fi
tmp=$(mktemp -d)
sh "$(dirname "$0")/apt-source.sh" cmocka "$tmp" || {
  echo "fetch-cmocka: could not fetch the source; put CMocka's source (src/cmocka.c, include/) in $dest" >&2; rm -rf "$tmp"; exit 1; }
src=$(find "$tmp" -maxdepth 3 -path '*/src/cmocka.c' -printf '%h\n' | head -n 1)
if [ -z "$src" ]; then echo "fetch-cmocka: apt-get source cmocka failed" >&2; rm -rf "$tmp"; exit 1; fi
top=$(dirname "$src")
mkdir -p "$dest/src" "$dest/include"
cp "$top"/src/cmocka.c "$dest/src/"
cp "$top"/include/*.h "$dest/include/"
cp "$top"/COPYING "$dest/" 2>/dev/null || true
ls "$tmp"/*.dsc 2>/dev/null | head -n 1 | xargs -r basename > "$dest/SOURCE" || true
rm -rf "$tmp"
echo "fetch-cmocka: CMocka source in $dest ($(cat "$dest/SOURCE" 2>/dev/null))" >&2
