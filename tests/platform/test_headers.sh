#!/bin/sh
# Every public header compiles on its own (first and only include) as C99
# and as C++, with the warnings a vendor's build may turn into errors.
#   sh tests/platform/test_headers.sh
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
CC=${CC:-cc}
CXX=${CXX:-c++}
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-hdr.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
command -v "$CXX" >/dev/null 2>&1 || { echo "test_headers: FAIL: no C++ compiler ($CXX; make deps installs g++)"; exit 1; }
fail=0 n=0
for h in "$root"/include/dhpsf/*.h; do
  name=dhpsf/$(basename "$h")
  printf '#include "%s"\nint dhpsf_header_test_unit;\n' "$name" >"$tmp/t.c"
  cp "$tmp/t.c" "$tmp/t.cpp"
  if ! $CC -std=c99 -Wall -Wextra -Wpedantic -Werror -Wstrict-prototypes -I"$root/include" \
      -c "$tmp/t.c" -o "$tmp/t.o" 2>"$tmp/log"; then
    echo "test_headers: FAIL: $name alone as C99:"; sed 's/^/  /' "$tmp/log"; fail=1
  fi
  if ! $CXX -std=c++11 -Wall -Wextra -Wpedantic -Werror -I"$root/include" \
      -c "$tmp/t.cpp" -o "$tmp/t.o" 2>"$tmp/log"; then
    echo "test_headers: FAIL: $name alone as C++11:"; sed 's/^/  /' "$tmp/log"; fail=1
  fi
  n=$((n + 1))
done
[ $fail = 0 ] && echo "test_headers: ok: $n public headers compile alone as C99 and C++11"
exit $fail
