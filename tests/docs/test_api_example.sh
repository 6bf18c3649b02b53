#!/bin/sh
# docs/api.md's complete example is compiled exactly as its "Build:" line
# says (warnings are errors there), against this tree's library through a
# dhpsf.pc like the installed one, then linked with a small driver and run
# on a textured frame: it must return 0 and fill depth and restored image.
#   B=build sh tests/docs/test_api_example.sh
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root" || exit 1
B=${B:-build}
say() { echo "test_api_example: $*"; }
fail() { say "FAIL: $*"; exit 1; }
[ -f "$B/libdhpsf.a" ] || fail "$B/libdhpsf.a not built (make lib)"
command -v pkg-config >/dev/null 2>&1 || fail "pkg-config not installed (make deps)"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dhpsf-apiex.XXXXXX") || exit 1
trap 'rm -rf "$tmp"' EXIT INT TERM
# the block after the heading, and the Build line's command
awk '/^## Example: depth and restored image/ { on = 1; next }
     on && /^```c$/ { code = 1; next }
     code && /^```$/ { exit }
     code { print }' docs/api.md > "$tmp/app.c"
[ -s "$tmp/app.c" ] || fail "no C block under the example's heading in docs/api.md"
build=$(sed -n 's/^Build: `\([^`]*\)`.*/\1/p' docs/api.md | head -1)
[ -n "$build" ] || fail "no 'Build: \`...\`' line in docs/api.md"
say "Build line: $build"
mkdir -p "$tmp/pc"
arith=0
case $B in *fixed*) arith=1 ;; esac
cat > "$tmp/pc/dhpsf.pc" <<PC
includedir=$root/include
libdir=$root/$B
Name: dhpsf
Description: dhpsf in the build tree
Version: 0
Libs: -L\${libdir} -l:libdhpsf.a
Libs.private: -lm
Cflags: -I\${includedir} -DDHPSF_ARITH_BUILD=$arith
PC
( cd "$tmp" && PKG_CONFIG_PATH="$tmp/pc" sh -c "$build" ) > "$tmp/build.log" 2>&1 || {
    cat "$tmp/build.log"; fail "the example does not build as its Build line says"; }
[ -f "$tmp/app.o" ] || fail "the Build line made no app.o"
say "ok: compiled as documented, no warning"
cat > "$tmp/main.c" <<'C'
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
int depth_of(const uint8_t *img, int w, int h, const char *caltext, size_t callen, float *depth, float *restored);
int main(int argc, char **argv)
{
    enum { W = 384, H = 256 };
    static uint8_t img[W * H];
    static float depth[W * H], restored[W * H];
    static char cal[1 << 16];
    uint32_t s = 12345;
    size_t n, i, finite = 0;
    FILE *f = argc > 1 ? fopen(argv[1], "rb") : NULL;
    int rc;
    if (!f) return 2;
    n = fread(cal, 1, sizeof cal, f);
    fclose(f);
    for (i = 0; i < W * H; i++) { s = s * 1103515245u + 12345u; img[i] = (uint8_t)(40 + (s >> 24) % 160); }
    for (i = 0; i < W * H; i++) depth[i] = restored[i] = -1.0f;
    rc = depth_of(img, W, H, cal, n, depth, restored);
    for (i = 0; i < W * H; i++) finite += isfinite(restored[i]) && restored[i] != -1.0f;
    printf("rc %d, restored samples finite %zu of %d, depth[0] %s\n", rc, finite, W * H,
           depth[0] == -1.0f ? "untouched" : "written");
    return rc == 0 && finite == (size_t)W * H && depth[0] != -1.0f ? 0 : 1;
}
C
cc -std=c99 -O1 -o "$tmp/app" "$tmp/main.c" "$tmp/app.o" $(PKG_CONFIG_PATH="$tmp/pc" pkg-config --static --libs dhpsf) \
    > "$tmp/link.log" 2>&1 || { cat "$tmp/link.log"; fail "the example does not link with pkg-config --libs"; }
out=$("$tmp/app" tests/data/good.cal) || { echo "$out"; fail "the example did not process a frame"; }
say "ok: $out"
