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
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "# executed aarch64 instructions per restoration tile (qemu-aarch64 TCG plugin, 1024x1024, M=256, q=4, depth + restore, one plane, one worker)"
for arith in float fixed; do
  prog=$float; [ "$arith" = fixed ] && prog=$fixed
  for n in 1 2; do
    "$qemu" -plugin "$plugin,out=$tmp/$arith.$n" "$prog" --frames $n > "$tmp/$arith.tiles"
  done
  tiles=$(awk '{print $4}' "$tmp/$arith.tiles")
  i1=$(awk '{print $2}' "$tmp/$arith.1"); i2=$(awk '{print $2}' "$tmp/$arith.2")
  per=$(( (i2 - i1) / tiles ))
  echo "aarch64_${arith}_instructions_per_tile $per insn"
  eval "ir_$arith=$per"
done
echo "aarch64_fixed_over_float_instructions $(awk -v a="$ir_fixed" -v b="$ir_float" 'BEGIN { printf "%.2f", a / b }') ratio (target <= 1.3)"
