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
if ! command -v apt-get >/dev/null 2>&1; then
  echo "fetch-cmocka: no apt-get here; put CMocka's source (src/cmocka.c, include/) in $dest" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo=sudo; else
    echo "fetch-cmocka: need root to enable deb-src; run as root, or put CMocka's source in $dest" >&2; exit 1; fi
fi
have_src() {
  grep -rqsE '^(Types:.*deb-src|deb-src )' /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null
}
if ! have_src; then
  echo "fetch-cmocka: enabling deb-src (derived from the existing apt sources)" >&2
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    grep -q 'debian' "$f" || continue
    sed -e 's/^Types: deb$/Types: deb-src/' "$f" | $sudo tee /etc/apt/sources.list.d/dhpsf-deb-src.sources >/dev/null
    break
  done
  if [ -f /etc/apt/sources.list ] && ! have_src; then
    sed -n -e 's/^deb \(.*debian.*\)/deb-src \1/p' /etc/apt/sources.list | $sudo tee /etc/apt/sources.list.d/dhpsf-deb-src.list >/dev/null
  fi
  $sudo apt-get update -qq
fi
command -v dpkg-source >/dev/null 2>&1 || $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq dpkg-dev
tmp=$(mktemp -d)
( cd "$tmp" && apt-get source -qq cmocka >/dev/null 2>&1 ) || {
  ( cd "$tmp" && $sudo apt-get update -qq && apt-get source -qq cmocka ) ; }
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
