#!/bin/sh
# Checks a KissFFT tree against scripts/kissfft.pin: the version (from the
# tree's SOURCE, CMakeLists.txt or Makefile, when it has one) and the SHA-256
# of every file the library compiles or includes. Runs in `make lib`: no
# network, no packages. KISSFFT_CHECK=0 accepts a mismatch with a warning
# (a vendor's patched tree, at the vendor's risk: src/fft.c mirrors 131's plans).
#   sh scripts/check-kissfft.sh DIR
set -eu
dir=$1
pin=$(dirname "$0")/kissfft.pin
want=$(awk '$1 == "version" { print $2 }' "$pin")
deb=$(awk '$1 == "debian" { print $2 }' "$pin")
problems=
# the version the tree says it is, if it says
have=
if [ -f "$dir/SOURCE" ]; then
  have=$(sed -n 's/^kissfft_\([0-9][0-9.]*[0-9]\).*/\1/p' "$dir/SOURCE" | head -n 1)
elif [ -f "$dir/CMakeLists.txt" ]; then
  have=$(sed -n 's/.*project *( *kissfft[^0-9]*VERSION *\([0-9.]*\).*/\1/p' "$dir/CMakeLists.txt" | head -n 1)
elif [ -f "$dir/Makefile" ]; then
  have=$(sed -n 's/^KFVER *= *\([0-9.]*\).*/\1/p' "$dir/Makefile" | head -n 1)
fi
if [ -n "$have" ] && [ "$have" != "$want" ]; then
  problems="$problems
  version $have, pinned $want"
fi
if command -v sha256sum >/dev/null 2>&1; then
  sum() { sha256sum "$1" | cut -d' ' -f1; }
elif command -v shasum >/dev/null 2>&1; then
  sum() { shasum -a 256 "$1" | cut -d' ' -f1; }
else
  echo "check-kissfft: neither sha256sum nor shasum found: cannot check $dir" >&2; exit 1
fi
for f in $(awk 'NF == 2 && length($1) == 64 { print $2 }' "$pin"); do
  expect=$(awk -v f="$f" 'NF == 2 && $2 == f { print $1 }' "$pin")
  if [ ! -f "$dir/$f" ]; then
    problems="$problems
  $f missing"
  elif [ "$(sum "$dir/$f")" != "$expect" ]; then
    problems="$problems
  $f differs (sha256 $(sum "$dir/$f"), pinned $expect)"
  fi
done
[ -z "$problems" ] && exit 0
msg="check-kissfft: $dir is not the pinned KissFFT $want ($deb):$problems"
if [ "${KISSFFT_CHECK:-1}" = 0 ]; then
  echo "$msg" >&2
  echo "check-kissfft: KISSFFT_CHECK=0: building with it anyway" >&2
  exit 0
fi
echo "$msg" >&2
echo "  use KissFFT $want (make deps fetches Debian's $deb; or KISSFFT_DIR=DIR with that tree)," >&2
echo "  or KISSFFT_CHECK=0 to build with this one at your own risk (src/fft.c mirrors $want's plans)." >&2
exit 1
