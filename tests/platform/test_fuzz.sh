#!/bin/sh
# A short, bounded run of the calibration fuzzers (make fuzz) as part of
# make check. Skipped (77) when clang or its libFuzzer runtime is missing.
# FUZZ_CHECK_SECONDS (default 10) per harness.
B=${B:-build}
root=$(cd "$(dirname "$0")/../.." && pwd)
command -v "${FUZZ_CC:-clang}" >/dev/null 2>&1 || { echo "fuzz_test: no ${FUZZ_CC:-clang}; skipped"; exit 77; }
t=$(mktemp -d "${TMPDIR:-/tmp}/fuzzprobe.XXXXXX") || exit 1
printf 'int LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n);\nint LLVMFuzzerTestOneInput(const unsigned char *d, unsigned long n) { (void)d; (void)n; return 0; }\n' >"$t/p.c"
if ! "${FUZZ_CC:-clang}" -fsanitize=fuzzer,address,undefined -o "$t/p" "$t/p.c" >/dev/null 2>&1; then
    rm -rf "$t"
    echo "fuzz_test: ${FUZZ_CC:-clang} has no libFuzzer runtime (install libclang-rt-14-dev); skipped"
    exit 77
fi
rm -rf "$t"
cd "$root" && ${MAKE:-make} -s fuzz B="$B" FUZZ_SECONDS="${FUZZ_CHECK_SECONDS:-10}"
