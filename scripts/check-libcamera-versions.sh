#!/bin/sh
# make check's second half for the libcamera port: the same port source
# built and tested against libcamera releases other than Debian's, each
# built from its source archive (scripts/libcamera-build.sh, cached).
# Usage: MAKE=make B=build sh scripts/check-libcamera-versions.sh ARCHIVE_DIR VERSION...
# For each VERSION: ARCHIVE_DIR/libcamera-VERSION.tar.gz is built (once),
# then `make check-libcamera-one` in $B/libcamera-VERSION with
# PKG_CONFIG_PATH at that build: the port, its unit test, the no-camera
# test, the virtual camera test. A missing archive is skipped with a
# message; a failed build or test fails. Prints one summary line per release.
set -u
dir=${1:?usage: $0 ARCHIVE_DIR VERSION...}
shift
MAKE=${MAKE:-make}
B=${B:-build}
here=$(cd "$(dirname "$0")" && pwd)

failed=0
summary=
for v in "$@"; do
  archive=$dir/libcamera-$v.tar.gz
  if [ ! -f "$archive" ]; then
    echo "libcamera $v: skipped: no $archive (the project's machines keep the source archives in" \
      "shared/third-party/ above the checkout; make LC_ARCHIVE_DIR=DIR names another folder;" \
      "the Debian build is tested either way)"
    summary="$summary
libcamera $v: skipped (no archive)"
    continue
  fi
  echo "== libcamera $v from $archive"
  start=$(date +%s)
  if ! pc=$(sh "$here/libcamera-build.sh" "$archive"); then
    echo "libcamera $v: FAIL: the library did not build"
    failed=$((failed + 1))
    summary="$summary
libcamera $v: FAIL (library build)"
    continue
  fi
  built=$(date +%s)
  found=$(PKG_CONFIG_PATH=$pc pkg-config --modversion libcamera 2>/dev/null)
  if [ "$found" != "$v" ]; then
    echo "libcamera $v: FAIL: pkg-config in $pc finds libcamera '$found'"
    failed=$((failed + 1))
    summary="$summary
libcamera $v: FAIL (pkg-config finds '$found')"
    continue
  fi
  # The release's own build directory: objects of one libcamera never meet
  # another's. LIBCAMERA=1: the port must build.
  if PKG_CONFIG_PATH=$pc $MAKE --no-print-directory LIBCAMERA=1 LC_ARCHIVE_VERSIONS= \
    B="$B/libcamera-$v" check-libcamera-one >"$B/libcamera-$v.log" 2>&1; then
    res=$(tail -n 1 "$B/libcamera-$v.log")
    grep -E '^(== |-- |ok |FAIL|SKIP|note)' "$B/libcamera-$v.log"
    summary="$summary
libcamera $v: $res (library $((built - start)) s, port and tests $(($(date +%s) - built)) s)"
  else
    tail -n 40 "$B/libcamera-$v.log"
    echo "libcamera $v: FAIL (log: $B/libcamera-$v.log)"
    failed=$((failed + 1))
    summary="$summary
libcamera $v: FAIL (port or tests; $B/libcamera-$v.log)"
  fi
done
echo "== the libcamera port against other releases:$summary"
[ "$failed" -eq 0 ]
