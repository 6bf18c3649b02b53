#!/bin/sh
# Fetch KissFFT's source from Debian's source package into $1 (default build/kissfft).
# KissFFT is third-party code: it is compiled into libdhpsf but never committed.
# If the machine has no deb-src entry, one is derived from the existing apt
# sources (same URIs, suites and keys) so that `apt-get source` can work.
set -eu
dest=${1:-build/kissfft}
if [ -f "$dest/kiss_fft.c" ]; then exit 0; fi
tmp=$(mktemp -d)
sh "$(dirname "$0")/apt-source.sh" kissfft "$tmp" || {
  echo "fetch-kissfft: could not fetch the source; pass KISSFFT_DIR=/path/to/kissfft to make" >&2; rm -rf "$tmp"; exit 1; }
src=$(find "$tmp" -maxdepth 2 -name kiss_fft.c -printf '%h\n' | head -n 1)
if [ -z "$src" ]; then echo "fetch-kissfft: apt-get source kissfft failed" >&2; exit 1; fi
mkdir -p "$dest"
cp "$src"/kiss_fft.c "$src"/kiss_fft.h "$src"/_kiss_fft_guts.h "$src"/kiss_fftr.c "$src"/kiss_fftr.h \
   "$src"/kiss_fft_log.h "$src"/COPYING "$dest"/ 2>/dev/null || cp "$src"/kiss_fft* "$src"/_kiss_fft_guts.h "$dest"/
ls "$src"/../*.dsc 2>/dev/null | head -n 1 | xargs -r basename > "$dest/SOURCE" || true
rm -rf "$tmp"
echo "fetch-kissfft: KissFFT source in $dest ($(cat "$dest/SOURCE" 2>/dev/null))" >&2
