#!/bin/sh
# The firmware example (examples/firmware/fw_main.c) run on this machine on
# the fixed build's integer interface: it exits 0 only when its depth comes
# out at the scene's 983.5 mm (±1 mm) and its restored image beats the coded
# frame. (make check-nofloat proves the same source links for Cortex-M4
# without floating point.)
set -u
cd "$(dirname "$0")/../.."
make --no-print-directory FIXED=1 B=build/fixed build/fixed/examples/fw-host >/dev/null 2>build/firmware-build.log || {
  echo "test_firmware: the host build of examples/firmware failed:"; tail -20 build/firmware-build.log; exit 1; }
build/fixed/examples/fw-host
rc=$?
[ $rc = 0 ] && echo "test_firmware: ok" || echo "test_firmware: FAIL: fw_main returned $rc (see the checks at its end)"
exit $rc
