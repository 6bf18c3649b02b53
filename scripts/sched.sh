#!/bin/sh
# make sched: the structural two-worker speed-up of the float build, from
# instruction counts (callgrind), so it does not depend on what else the
# machine runs. dhpsf-bench --sched W processes one 1024x1024 frame (M = 256,
# q = 4, one plane, depth + restore) through a serial runner that dumps the
# count after every job and before every batch; then for W workers taking
# the jobs of each batch in index order (as the pthread runner does, each the
# next free one), the critical path is the serial part plus every batch's
# longest worker, and work / critical path the speed-up this schedule allows
# on an idle machine with no memory contention: the bound wall clock cannot
# beat. RESTORE_Q=R sets restore_q, WORKERS=W the worker count (2), PLANES=3
# an RGB frame.
set -eu
B=${B:-build}
W=${WORKERS:-2}
RQ="${RESTORE_Q:+--restore-q $RESTORE_Q}${PLANES:+ --planes $PLANES}"
command -v valgrind >/dev/null 2>&1 || { echo "# sched: valgrind not installed"; exit 0; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
valgrind --tool=callgrind --dump-instr=no --callgrind-out-file="$tmp/cg" "$B/dhpsf-bench" --sched "$W" $RQ \
  > "$tmp/out" 2>/dev/null
n=$(ls "$tmp" | grep -c '^cg\.')
i=1
while [ "$i" -le "$n" ]; do
  awk '/^desc: Trigger: Client Request:/ { sub(/^desc: Trigger: Client Request: /, ""); d = $0 }
       /^summary:/ { print d "|" $2 }' "$tmp/cg.$i"
  i=$((i + 1))
done | awk -F'|' -v W="$W" -v tag="${PLANES:+rgb_}${RESTORE_Q:+rq${RESTORE_Q}_}" '
  function flush(   k, j, best, m) {
    if (nj == 0) return
    for (k = 0; k < W; k++) t[k] = 0
    for (j = 0; j < nj; j++) {         # the next job to the worker free first
      best = 0
      for (k = 1; k < W; k++) if (t[k] < t[best]) best = k
      t[best] += c[j]
    }
    m = 0
    for (k = 0; k < W; k++) if (t[k] > m) m = t[k]
    path += m; batches++; jobs += nj; nj = 0
  }
  $1 == "setup" { next }
  $1 ~ /^serial/ { flush(); serial += $2; next }
  $1 ~ /^job/ { c[nj++] = $2; work += $2; if ($2 > maxjob) maxjob = $2; next }
  END {
    flush()
    total = work + serial
    printf "%ssched_batches %d count (%d jobs, one frame)\n", tag, batches, jobs
    printf "%ssched_work_mi %.1f Mi (jobs %.1f, serial %.1f)\n", tag, total / 1e6, work / 1e6, serial / 1e6
    printf "%ssched_critical_path_%dw_mi %.1f Mi\n", tag, W, (path + serial) / 1e6
    printf "%ssched_speedup_bound_%dw %.3f ratio (batches alone: %.3f)\n", tag, W, total / (path + serial), work / path
  }'
