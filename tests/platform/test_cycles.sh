#!/bin/sh
# The core's files call each other one way only (issue #17): no two objects
# of the float or the fixed core each use a symbol the other defines
# (scripts/check-cycles.sh). The checker itself is shown a pair that does.
#   B=build sh tests/platform/test_cycles.sh
set -u
cd "$(dirname "$0")/../.."
B=${B:-build}
command -v nm >/dev/null 2>&1 || { echo "FAIL: nm not found (binutils)"; exit 1; }
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-cycles.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
fail=0
# the checker must catch a cycle
printf 'int b(int);\nint a(int x) { return x ? b(x - 1) : 0; }\n' > "$tmp/a.c"
printf 'int a(int);\nint b(int x) { return x ? a(x - 1) : 1; }\n' > "$tmp/b.c"
(cd "$tmp" && ${CC:-cc} -c a.c b.c) || { echo "FAIL: cannot compile the checker's sample"; exit 1; }
if sh scripts/check-cycles.sh "$tmp" >/dev/null; then
    echo "FAIL: check-cycles.sh did not see the cycle a <-> b"; fail=1
else
    echo "ok: the checker sees a <-> b"
fi
for d in "$B/core" build/fixed/core; do
    if [ ! -d "$d" ]; then
        [ "$d" = build/fixed/core ] && make --no-print-directory FIXED=1 lib >/dev/null 2>&1
    fi
    [ -d "$d" ] || { echo "FAIL: $d not built"; fail=1; continue; }
    if out=$(sh scripts/check-cycles.sh "$d"); then echo "ok: $out"; else echo "FAIL: $out"; fail=1; fi
done
exit $fail
