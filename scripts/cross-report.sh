#!/bin/sh
# Report of `make cross` (mk/cross.mk): sizes of the Cortex-M7 static
# library, of a linked image that uses the whole pipeline, the float and
# libm symbols the library needs, and the workspace for M = 128 and 256 as
# the target's own code computes it (tools/cross-probe/cross-probe.c under qemu-arm).
#   sh scripts/cross-report.sh PREFIX BUILD_DIR CFLAGS
set -eu
prefix=$1
dir=$2
flags=$3
lib=$dir/libdhpsf.a
elf=$dir/cross-probe.elf
map=$dir/cross-probe.map
arith=float
case " $flags " in *" -mfloat-abi=soft "*) arith="fixed (FIXED=1, soft-float ABI)" ;; esac

echo "== Cortex-M7: $($prefix""gcc --version | head -n 1)"
echo "   flags: $flags"
echo "   library: $lib ($arith)"
echo
echo "-- library objects (${prefix}size, bytes)"
${prefix}size -t "$lib" | sed -e "s| (ex $lib)||" -e 's/^/   /'
echo
# Code the firmware pays for: input sections of the linked probe image by origin.
echo "-- linked image: tools/cross-probe/cross-probe.c + every processing call, -Wl,--gc-sections"
${prefix}size -A "$elf" | awk '$1 == ".text" || $1 == ".rodata" || $1 == ".data" || $1 == ".bss" { printf "   %-8s %8d\n", $1, $2 }'
awk '
/^Linker script and memory map/ { go = 1; next }
!go { next }
function hex(s,   i, v, c) {
    v = 0; s = tolower(s); sub(/^0x/, "", s);
    for (i = 1; i <= length(s); i++) { c = index("0123456789abcdef", substr(s, i, 1)); v = v * 16 + c - 1; }
    return v;
}
function add(sz, file,   k) {
    if (file ~ /libdhpsf\.a/) k = "libdhpsf";
    else if (file ~ /libm(_nano)?\.a/) k = "libm";
    else if (file ~ /libc(_nano)?\.a/) k = "libc";
    else if (file ~ /libgcc\.a/) k = "libgcc";
    else k = "probe+crt";
    code[k] += hex(sz);
}
pending != "" {
    if ($1 ~ /^0x/ && NF >= 3) add($2, $3);
    pending = "";
    next
}
$1 ~ /^\.(text|rodata)/ {
    if (NF >= 4 && $2 ~ /^0x/) add($3, $4); else if (NF == 1) pending = $1;
}
END {
    printf "   code+rodata by origin:";
    n = split("libdhpsf libm libc libgcc probe+crt", ks, " ");
    for (i = 1; i <= n; i++) { printf " %s %d", ks[i], code[ks[i]]; total += code[ks[i]]; }
    printf " (total %d bytes, %.1f KiB)\n", total, total / 1024.0;
}' "$map"
echo
fpat='^__aeabi_([fd]|[ui]?[l]?[2][fd]|[fd]2)|^__(add|sub|mul|div|eq|ne|lt|le|gt|ge|un|extend|trunc|fix|float)[a-z]*[sd]f'
mpat='^(a?(sin|cos|tan)h?|atan2|exp2?|expm1|log(2|10|1p)?|sqrt|pow|floor|ceil|round|lround|trunc|fmod|fabs|fmax|fmin|erfc?|hypot|ldexp|frexp|modf|cbrt|nearbyint|rint)f?$'
# per archive member: the floating-point helpers and libm functions it calls
echo "-- floating-point helpers / libm functions each library object calls (undefined symbols)"
${prefix}nm -u "$lib" 2>/dev/null | awk -v fp="$fpat" -v lm="$mpat" '
/^$/ { next }
/:$/ { obj = $1; sub(/:$/, "", obj); next }
{ s = $NF; if (s ~ fp) f[obj] = f[obj] " " s; else if (s ~ lm) m[obj] = m[obj] " " s; seen[obj] = 1 }
END { n = 0; for (o in seen) if (f[o] != "" || m[o] != "") { printf "   %-18s float:%s  libm:%s\n", o, (f[o] == "" ? " none" : f[o]), (m[o] == "" ? " none" : m[o]); n++ }
      if (!n) print "   none" }' | sort
# and what actually reached the linked image
ff=$(${prefix}nm "$elf" | awk '$2 ~ /^[TtWw]$/ {print $3}' | grep -E "$fpat" | tr '\n' ' ' || true)
mm=$(${prefix}nm "$elf" | awk '$2 ~ /^[TtWw]$/ {print $3}' | grep -E "$mpat" | tr '\n' ' ' || true)
echo "-- in the linked image: floating-point helpers: ${ff:-none}; libm: ${mm:-none}"
echo
if command -v qemu-arm >/dev/null 2>&1; then
  echo "-- workspace (dhpsf_workspace_size, run on the M7 build's own code under qemu-arm -cpu max, q = 4,"
  echo "   the standard test calibration p 6.5..7.5 px, sigma 1.3 px)"
  qemu-arm -cpu max "$elf" | sed -e 's/^/   /'
else
  echo "-- workspace: qemu-arm not installed (apt-get install --no-install-recommends qemu-user); not computed"
fi
