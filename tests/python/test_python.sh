#!/bin/sh
# The Python module (ports/python/, docs/python.md): pytest on tests/python/test_*.py
# with Debian's interpreter, against $B/python/dhpsf.so (make python; make check
# builds it; so does make check-python, with the programs the tests compare with).
# Exit 77 (skipped) while the module or those programs are not built or pytest is
# not installed; pytest finding no test (its exit 5) is a failure.
#   B=build sh tests/python/test_python.sh [PYTEST ARGS...]

B=${B:-build}
PYTHON=${PYTHON:-/usr/bin/python3}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
case $B in /*) build=$B ;; *) build=$root/$B ;; esac

if [ ! -f "$build/python/dhpsf.so" ]; then
    echo "SKIP: $build/python/dhpsf.so not built (make python)"
    exit 77
fi
for t in dhpsf dhpsf-sim dhpsf-calib dhpsf-caltool; do
    if [ ! -x "$build/$t" ]; then
        echo "SKIP: $build/$t not built: the results are compared with the programs' (make tools, or make check-python)"
        exit 77
    fi
done
if ! "$PYTHON" -c 'import pytest' 2>/dev/null; then
    echo "SKIP: pytest is not installed for $PYTHON (make deps installs python3-pytest)"
    exit 77
fi
set -- "$here"/test_*.py "$@"
if [ ! -f "$1" ]; then
    echo "FAIL: no tests/python/test_*.py"
    exit 1
fi

cd "$root" || exit 1
DHPSF_BUILD=$build PYTHONPATH=$build/python:$here${PYTHONPATH:+:$PYTHONPATH} \
    "$PYTHON" -m pytest -q -p no:cacheprovider --rootdir "$here" "$@"
rc=$?
case $rc in
0) exit 0 ;;
5) echo "FAIL: pytest collected no tests"; exit 1 ;;
*) echo "FAIL: pytest exit $rc"; exit 1 ;;
esac
