#!/bin/sh
# make bench-aarch64 (mk/cross.mk): executed aarch64 instructions per tile of
# the float and the fixed build, counted by a TCG plugin under qemu-user.
#   sh scripts/bench-aarch64.sh QEMU PLUGIN FLOAT_PROGRAM FIXED_PROGRAM
# Each program (tools/frames/dhpsf-frames.c) runs 1 and 2 frames; the
# difference over the frame's tiles is the per-tile cost without the set-up,
# as make bench does under callgrind. Guest instructions do not depend on the
# host's load.
set -eu
qemu=$1 plugin=$2 float=$3 fixed=$4
nm=${NM:-aarch64-linux-gnu-nm}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# executed aarch64 instructions per restoration tile (qemu-aarch64 TCG plugin, 1024x1024, M=256, q=4, depth + restore, one plane, one worker)"
for arith in float fixed; do
  prog=$float; [ "$arith" = fixed ] && prog=$fixed
  for n in 1 2; do
    "$qemu" -plugin "$plugin,out=$tmp/$arith.$n,prof=$tmp/$arith.prof.$n" "$prog" --frames $n > "$tmp/$arith.tiles"
  done
  tiles=$(awk '{print $4}' "$tmp/$arith.tiles")
  i1=$(awk '{print $2}' "$tmp/$arith.1"); i2=$(awk '{print $2}' "$tmp/$arith.2")
  per=$(( (i2 - i1) / tiles ))
  echo "aarch64_${arith}_instructions_per_tile $per insn"
  eval "ir_$arith=$per"
  # the split by function (the block's start address in the symbol table of
  # the static program), the difference of the two runs, the largest first
  if command -v "$nm" >/dev/null 2>&1; then
    "$nm" -n "$prog" | awk '$2 ~ /^[tTwW]$/ { print $1, $3 }' > "$tmp/syms"
    for n in 1 2; do
      awk 'NR == FNR { a[NR] = $1; f[NR] = $2; ns = NR; next }
           $1 != "unplaced" {
             pc = $1; lo = 1; hi = ns
             # the last symbol at or below pc (addresses as fixed-width hex)
             pcs = sprintf("%016s", pc); gsub(" ", "0", pcs)
             while (lo < hi) { mid = int((lo + hi + 1) / 2); if (a[mid] <= pcs) lo = mid; else hi = mid - 1 }
             s[f[lo]] += $2 }
           END { for (k in s) print k, s[k] }' "$tmp/syms" "$tmp/$arith.prof.$n" > "$tmp/$arith.fn.$n"
    done
    awk -v tiles="$tiles" -v a="$arith" 'NR == FNR { one[$1] = $2; next }
         { d = ($2 - one[$1]) / tiles; if (d > 20000) printf "aarch64_%s_insn_per_tile_%s %.0f insn\n", a, $1, d }' \
      "$tmp/$arith.fn.1" "$tmp/$arith.fn.2" | sort -k2 -n -r | head -14
  fi
done
echo "aarch64_fixed_over_float_instructions $(awk -v a="$ir_fixed" -v b="$ir_float" 'BEGIN { printf "%.2f", a / b }') ratio (target <= 1.3)"
