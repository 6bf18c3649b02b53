#!/bin/sh
# make check: the fixed build's KissFFT plans against KissFFT's own
# (tests/platform/kissplan.c), built in build/fixed like tests/platform/test_fixed.sh does.
set -u
cd "$(dirname "$0")/../.."
make --no-print-directory FIXED=1 B=build/fixed build/fixed/tests/kissplan >/dev/null 2>build/kissplan-build.log || {
  echo "test_kissplan: the fixed build of tests/platform/kissplan.c failed:"; tail -20 build/kissplan-build.log; exit 1; }
exec build/fixed/tests/kissplan
