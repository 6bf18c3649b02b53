#!/bin/sh
# The shared library's ABI: SONAME libdhpsf.so.<major of the header>, and
# every symbol it exports is declared in an installed header (include/dhpsf),
# checked by compiling a reference to each one against those headers alone;
# and every function a header marks DHPSF_API is exported by libdhpsf.so or
# defined in one of the $B/libdhpsf_*.a port libraries.
#   B=build sh tests/platform/test_abi.sh
set -u
B=${B:-build}
root=$(cd "$(dirname "$0")/../.." && pwd)
so=$B/libdhpsf.so
CC=${CC:-cc}
if [ ! -f "$so" ]; then
  echo "test_abi: FAIL: $so not built (make lib)"; exit 1
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-abi.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
fail=0

major=$(awk '$1 == "#define" && $2 == "DHPSF_VERSION_MAJOR" { print $3 }' "$root/include/dhpsf/dhpsf.h")
soname=$(readelf -d "$so" | sed -n 's/.*Library soname: \[\(.*\)\].*/\1/p')
if [ "$soname" != "libdhpsf.so.$major" ]; then
  echo "test_abi: FAIL: SONAME '$soname', expected libdhpsf.so.$major"; fail=1
else
  echo "test_abi: SONAME $soname"
fi

# exported (defined, global) dynamic symbols, without the linker's own
nm -D --defined-only "$so" | awk '$2 ~ /^[A-Z]$/ { sub(/@.*/, "", $3); print $3 }' |
  grep -v -x -e _init -e _fini -e __bss_start -e _edata -e _end | sort -u >"$tmp/exported"
n=$(wc -l <"$tmp/exported")
{
  for h in "$root"/include/dhpsf/*.h; do echo "#include \"dhpsf/$(basename "$h")\""; done
  echo "const void *dhpsf_abi_refs[] = {"
  sed 's/.*/    (const void *)\&&,/' "$tmp/exported"
  echo "};"
} >"$tmp/refs.c"
if LC_ALL=C $CC -std=gnu99 -Werror -I"$root/include" -c "$tmp/refs.c" -o "$tmp/refs.o" 2>"$tmp/cc.log"; then
  echo "test_abi: $n exported symbols, each declared in include/dhpsf/"
else
  echo "test_abi: FAIL: exported but not declared in an installed header (make it static, or declare it in include/dhpsf/ with DHPSF_API):"
  sed -n "s/.*'\([A-Za-z_0-9]*\)' undeclared.*/  \1/p" "$tmp/cc.log" | sort -u
  grep -q undeclared "$tmp/cc.log" || sed 's/^/  /' "$tmp/cc.log"
  fail=1
fi

# every function a public header declares carries DHPSF_API (else the shared
# library hides it and a program linking -ldhpsf fails)
bare=$(grep -nE '^(const |unsigned |struct )?[a-z_][a-z0-9_]* \**dhpsf_[a-z0-9_]*\(' "$root"/include/dhpsf/*.h |
  grep -v ':typedef ' | sed "s|^$root/||")
if [ -n "$bare" ]; then
  echo "test_abi: FAIL: public functions declared without DHPSF_API:"
  echo "$bare" | sed 's/^/  /'
  fail=1
fi

# the other direction: what the headers promise is there
sed -n 's/^DHPSF_API [^(]*[ *]\(dhpsf_[a-z0-9_]*\)(.*/\1/p' "$root"/include/dhpsf/*.h | sort -u >"$tmp/declared"
: >"$tmp/ports"
for a in "$B"/libdhpsf_*.a; do
  [ -f "$a" ] && nm --defined-only "$a" 2>/dev/null | awk '$2 == "T" { print $3 }' >>"$tmp/ports"
done
cat "$tmp/exported" "$tmp/ports" | sort -u >"$tmp/have"
missing=$(comm -23 "$tmp/declared" "$tmp/have")
# the ports' functions are only checked when their library was built
for s in $missing; do
  case $s in
  dhpsf_capture_*) [ -f "$B/libdhpsf_capture.a" ] || continue ;;
  esac
  echo "test_abi: FAIL: $s is declared DHPSF_API but neither libdhpsf.so nor a $B/libdhpsf_*.a defines it"
  fail=1
done
[ $fail = 0 ] && echo "test_abi: ok: $(wc -l <"$tmp/declared") DHPSF_API functions declared, all defined"
exit $fail
