#!/bin/sh
# make check-sanitize from make check (mk/sanitize.mk): the library, the unit
# tests and the tools under ASan + UBSan (float and FIXED=1) and the thread
# runner's users under TSan; any sanitizer report fails. Skipped (77) when
# GCC's sanitizer runtimes are missing and cannot be installed (not root).
# B comes from the calling make.
cd "$(dirname "$0")/../.." || exit 1
probe=$(mktemp -d "${TMPDIR:-/tmp}/sanprobe.XXXXXX") || exit 1
printf 'int main(void) { return 0; }\n' >"$probe/p.c"
ok=1
for s in address,undefined thread; do
    ${CC:-gcc} -fsanitize=$s -o "$probe/p" "$probe/p.c" >/dev/null 2>&1 || ok=0
done
rm -rf "$probe"
if [ "$ok" = 0 ] && [ "$(id -u)" != 0 ]; then
    echo "sanitize_test: SKIPPED: gcc cannot link -fsanitize=address,undefined and thread"
    echo "  (apt-get install --no-install-recommends libasan8 libubsan1 libtsan2; make deps does)"
    exit 77
fi
# run.sh is not a recursive make rule: drop the caller's jobserver (its pipes
# are not ours); the sets choose their own -j
MAKEFLAGS=$(printf '%s' "${MAKEFLAGS:-}" | sed -e 's/--jobserver-[a-z]*=[^ ]*//g' -e 's/\(^\| \)-j[0-9]*//g')
export MAKEFLAGS
exec make --no-print-directory B="${B:-build}" check-sanitize
