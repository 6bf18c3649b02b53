#!/bin/sh
# make bench: wall-clock figures of the float and the fixed build (best of 5
# runs each; one worker, and `threads` workers for *_mt_*), then instruction
# counts per tile under callgrind, which do not depend on what else the
# machine is doing. THREADS=N sets the worker count (default: online cores).
set -eu
B=${B:-build}
T=${THREADS:+--threads $THREADS}
echo "# load: $(uptime | sed 's/.*load average/load average/')"
echo "# float build"
"$B/dhpsf-bench" $T
echo "# fixed build"
build/fixed/dhpsf-bench $T | sed 's/^/fixed_/'
if command -v valgrind >/dev/null 2>&1; then
  echo "# instructions per restoration tile (callgrind, 1024x1024, M=256, q=4, depth + restore, one plane, one worker)"
  tmp=$(mktemp -d)
  for arith in float fixed; do
    bin="$B/dhpsf-bench"; [ "$arith" = fixed ] && bin=build/fixed/dhpsf-bench
    for n in 1 2; do
      valgrind --tool=callgrind --callgrind-out-file="$tmp/$arith.$n" "$bin" --frames $n --threads 1 > "$tmp/$arith.tiles" 2>/dev/null
    done
    tiles=$(awk '{print $4}' "$tmp/$arith.tiles")
    i1=$(awk '/^summary:/{print $2}' "$tmp/$arith.1"); i2=$(awk '/^summary:/{print $2}' "$tmp/$arith.2")
    echo "${arith}_instructions_per_tile $(( (i2 - i1) / tiles )) Ir"
    eval "ir_$arith=$(( (i2 - i1) / tiles ))"
  done
  echo "fixed_over_float_instructions $(awk -v a="$ir_fixed" -v b="$ir_float" 'BEGIN { printf "%.2f", a / b }') ratio (target <= 1.3)"
  rm -rf "$tmp"
else
  echo "# valgrind not installed: no instruction counts (apt-get install valgrind)"
fi
