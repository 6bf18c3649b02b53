#!/bin/sh
# Fetch KissFFT's source from Debian's source package into $1 (default build/kissfft).
# KissFFT is third-party code: it is compiled into libdhpsf but never committed.
# If the machine has no deb-src entry, one is derived from the existing apt
# sources (same URIs, suites and keys) so that `apt-get source` can work.
set -eu
dest=${1:-build/kissfft}
if [ -f "$dest/kiss_fft.c" ]; then exit 0; fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "fetch-kissfft: no apt-get here; pass KISSFFT_DIR=/path/to/kissfft to make" >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo=sudo; else
    echo "fetch-kissfft: need root to enable deb-src; run as root, or pass KISSFFT_DIR=" >&2; exit 1; fi
fi
have_src() {
  grep -rqsE '^(Types:.*deb-src|deb-src )' /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null
}
if ! have_src; then
  echo "fetch-kissfft: enabling deb-src (derived from the existing apt sources)" >&2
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
( cd "$tmp" && apt-get source -qq kissfft >/dev/null 2>&1 ) || {
  ( cd "$tmp" && $sudo apt-get update -qq && apt-get source -qq kissfft ) ; }
src=$(find "$tmp" -maxdepth 2 -name kiss_fft.c -printf '%h\n' | head -n 1)
if [ -z "$src" ]; then echo "fetch-kissfft: apt-get source kissfft failed" >&2; exit 1; fi
mkdir -p "$dest"
cp "$src"/kiss_fft.c "$src"/kiss_fft.h "$src"/_kiss_fft_guts.h "$src"/kiss_fftr.c "$src"/kiss_fftr.h \
   "$src"/kiss_fft_log.h "$src"/COPYING "$dest"/ 2>/dev/null || cp "$src"/kiss_fft* "$src"/_kiss_fft_guts.h "$dest"/
ls "$src"/../*.dsc 2>/dev/null | head -n 1 | xargs -r basename > "$dest/SOURCE" || true
rm -rf "$tmp"
echo "fetch-kissfft: KissFFT source in $dest ($(cat "$dest/SOURCE" 2>/dev/null))" >&2
