#!/bin/sh
# make bench: wall-clock figures of the float and the fixed build (best of 5
# runs each, one core), then instruction counts per tile under callgrind,
# which do not depend on what else the machine is doing.
set -eu
B=${B:-build}
echo "# float build"
"$B/dhpsf-bench"
echo "# fixed build"
build/fixed/dhpsf-bench | sed 's/^/fixed_/'
if command -v valgrind >/dev/null 2>&1; then
  echo "# instructions per tile (callgrind, 1024x1024, M=256, q=4, depth + restore, one plane)"
  tmp=$(mktemp -d)
  for arith in float fixed; do
    bin="$B/dhpsf-bench"; [ "$arith" = fixed ] && bin=build/fixed/dhpsf-bench
    for n in 1 2; do
      valgrind --tool=callgrind --callgrind-out-file="$tmp/$arith.$n" "$bin" --frames $n > "$tmp/$arith.tiles" 2>/dev/null
    done
    tiles=$(awk '{print $4}' "$tmp/$arith.tiles")
    i1=$(awk '/^summary:/{print $2}' "$tmp/$arith.1"); i2=$(awk '/^summary:/{print $2}' "$tmp/$arith.2")
    echo "${arith}_instructions_per_tile $(( (i2 - i1) / tiles )) Ir"
  done
  rm -rf "$tmp"
else
  echo "# valgrind not installed: no instruction counts (apt-get install valgrind)"
fi
