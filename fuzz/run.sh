#!/bin/sh
# Runs the calibration fuzzers for a bounded time each (make fuzz).
#   sh fuzz/run.sh BUILD_DIR SECONDS
# Seeds: fuzz/corpus/text/*.txt (committed), and their blobs, generated here
# with dhpsf-caltool so that they always match the current blob format. New
# inputs go to BUILD_DIR/fuzz/corpus-*, never into the source tree; a crash
# leaves BUILD_DIR/fuzz/crash-* and fails the run.
set -u
B=${1:-build}
SECONDS_EACH=${2:-20}
here=$(cd "$(dirname "$0")" && pwd)
F=$B/fuzz
mkdir -p "$F/seed-blob" "$F/corpus-text" "$F/corpus-blob"
for t in "$here"/corpus/text/*.txt; do
    "$B/dhpsf-caltool" convert "$t" "$F/seed-blob/$(basename "$t" .txt).bin" >/dev/null || exit 1
done
rc=0
for h in text blob; do
    case $h in
    text) seeds=$here/corpus/text; extra="-dict=$here/calib_text.dict" ;;
    blob) seeds=$F/seed-blob; extra= ;;
    esac
    log=$F/fuzz_calib_$h.log
    # -max_len: the largest blob plus some padding; -timeout: a hang is a bug
    "$F/fuzz_calib_$h" -max_total_time="$SECONDS_EACH" -max_len=32768 -timeout=10 -rss_limit_mb=2048 \
        -print_final_stats=1 -artifact_prefix="$F/crash-$h-" $extra "$F/corpus-$h" "$seeds" >"$log" 2>&1
    r=$?
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1)
    corp=$(ls "$F/corpus-$h" | wc -l)
    if [ "$r" -eq 0 ]; then
        echo "fuzz_calib_$h: ${runs:-?} executions in ${secs:-?} s, $cov, corpus $corp files, no crash"
    else
        echo "fuzz_calib_$h: FAILED (exit $r) after ${runs:-?} executions; see $log and $F/crash-$h-*"
        grep -E 'ERROR|SUMMARY|property violated|runtime error' "$log" | head -5
        rc=1
    fi
done
exit $rc
