#!/bin/sh
# The unit and end-to-end suite again, on the fixed-point build (make FIXED=1):
# the same assertions hold in integers (tests adapt where a build differs,
# e.g. the fixed build takes no float samples).
set -u
cd "$(dirname "$0")/../.."
tests=$(ls tests/unit/test_*.c | sed 's|tests/unit/\(.*\)\.c|build/fixed/tests/\1|')
make --no-print-directory FIXED=1 B=build/fixed $tests build/fixed/tests/noalloc.so >/dev/null 2>build/fixed-test-build.log || {
  echo "fixed_test: the fixed build of the tests failed:"; tail -20 build/fixed-test-build.log; exit 1; }
RUN_SCRIPTS=0 B=build/fixed sh tests/run.sh $tests
