#!/bin/sh
# make check-cross from make check (tests/run.sh runs every tests/*_test.sh):
# the test suite built for aarch64 and armhf Linux and run under qemu-user,
# and the fixed build's golden vectors bit for bit on x86-64, aarch64, armhf
# (mk/cross.mk, docs/cross.md). Skipped (77) when the cross tools are missing
# and cannot be installed (not root). B and FIXED come from the calling make.
cd "$(dirname "$0")/../.." || exit 1
missing=
for t in aarch64-linux-gnu-gcc arm-linux-gnueabihf-gcc qemu-aarch64 qemu-arm; do
  command -v "$t" >/dev/null 2>&1 || missing="$missing $t"
done
if [ -n "$missing" ] && [ "$(id -u)" != 0 ]; then
  echo "cross_test: SKIPPED: missing$missing; as root, make check-cross installs them"
  echo "  (apt-get install --no-install-recommends gcc-aarch64-linux-gnu gcc-arm-linux-gnueabihf"
  echo "   libc6-dev-arm64-cross libc6-dev-armhf-cross qemu-user dpkg-dev)"
  exit 77
fi
jobs=$(nproc 2>/dev/null || echo 2)
# run.sh is not a recursive make rule: drop the caller's jobserver (its pipes are
# not ours) and run the architectures in parallel on our own -j
MAKEFLAGS=$(printf '%s' "${MAKEFLAGS:-}" | sed -e 's/--jobserver-[a-z]*=[^ ]*//g' -e 's/\(^\| \)-j[0-9]*//g')
export MAKEFLAGS
exec make --no-print-directory -j"$jobs" B="${B:-build}" check-cross
