#!/bin/sh
# make check: the fixed build's KissFFT plans against KissFFT's own
# (tests/kissplan.c), built in build/fixed like tests/fixed_test.sh does.
set -u
cd "$(dirname "$0")/.."
make --no-print-directory FIXED=1 B=build/fixed build/fixed/tests/kissplan >/dev/null 2>build/kissplan-build.log || {
  echo "kissplan_test: the fixed build of tests/kissplan.c failed:"; tail -20 build/kissplan-build.log; exit 1; }
exec build/fixed/tests/kissplan
