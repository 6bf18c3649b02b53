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
    # the split: instructions per tile of each function (exclusive), the
    # difference of the two runs, the largest first
    if command -v callgrind_annotate >/dev/null 2>&1; then
      for n in 1 2; do
        callgrind_annotate --auto=no --threshold=100 "$tmp/$arith.$n" 2>/dev/null |
          awk '/file:function/ { p = 1; next }
               p && $1 ~ /^[0-9,]+$/ { c = $1; gsub(",", "", c); sub(/^[^)]*\) +/, ""); f = $1; sub(/^.*:/, "", f); s[f] += c }
               END { for (f in s) print f, s[f] }' > "$tmp/$arith.fn.$n"
      done
      awk -v tiles="$tiles" -v a="$arith" 'NR == FNR { one[$1] = $2; next }
           { d = ($2 - one[$1]) / tiles; if (d > 20000) printf "%s_ir_per_tile_%s %.0f Ir\n", a, $1, d }' \
        "$tmp/$arith.fn.1" "$tmp/$arith.fn.2" | sort -k2 -n -r | head -14
    fi
  done
  echo "fixed_over_float_instructions $(awk -v a="$ir_fixed" -v b="$ir_float" 'BEGIN { printf "%.2f", a / b }') ratio (x86-64; target <= 2.5, aarch64 <= 1.3: make bench-aarch64)"
  rm -rf "$tmp"
  echo "# the schedule's own two-worker bound (scripts/sched.sh: instruction counts per job, no clock)"
  B="$B" sh scripts/sched.sh
else
  echo "# valgrind not installed: no instruction counts (apt-get install valgrind)"
fi
