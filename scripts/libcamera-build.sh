#!/bin/sh
# Builds a libcamera source archive (a `git archive` of a release tag, e.g.
# ../shared/third-party/libcamera-0.7.2.tar.gz) once into a cache folder and
# prints the pkg-config directory of the result on stdout, for
#   PKG_CONFIG_PATH=$(sh scripts/libcamera-build.sh ARCHIVE) make ...
# Usage: scripts/libcamera-build.sh ARCHIVE
# Environment:
#   DHPSF_LC_CACHE  cache folder (default ${XDG_CACHE_HOME:-$HOME/.cache}/dhpsf/libcamera)
#   DHPSF_LC_JOBS   ninja jobs (default 2; the machine may be shared)
# A build is keyed by the archive's name and checksum, finished builds are
# never redone, and two builds of one archive at once wait for each other
# (flock), so parallel `make check` runs share one build.
set -eu
archive=${1:?usage: $0 ARCHIVE}
[ -f "$archive" ] || { echo "libcamera-build: $archive: no such file" >&2; exit 1; }
cache=${DHPSF_LC_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/dhpsf/libcamera}
jobs=${DHPSF_LC_JOBS:-2}

name=$(basename "$archive" .tar.gz)
sum=$(sha256sum "$archive" | cut -c1-12)
dest=$cache/$name-$sum
log=$cache/$name-$sum.log

pcdir() { dirname "$(find "$dest/inst" -name libcamera.pc -path '*pkgconfig*' | head -n 1)"; }

mkdir -p "$cache"
exec 9>"$cache/.$name-$sum.lock"
flock 9
if [ -f "$dest/.done" ]; then
  pcdir
  exit 0
fi

# Meson and libcamera's code generators need Debian's python3 with ply,
# jinja2 and yaml, not a python3 that happens to come first on PATH.
sh "$(dirname "$0")/deps.sh" meson ninja-build pkg-config g++ python3-yaml python3-ply \
  python3-jinja2 libyaml-dev libudev-dev libgnutls28-dev libyuv-dev >&2
PATH=/usr/bin:$PATH
export PATH

echo "libcamera-build: building $name into $dest (log: $log)" >&2
rm -rf "$dest" "$dest.tmp"
mkdir -p "$dest.tmp"
start=$(date +%s)
{
  tar -xzf "$archive" -C "$dest.tmp"
  src=$(find "$dest.tmp" -mindepth 1 -maxdepth 1 -type d | head -n 1)
  # Only the library and the virtual pipeline handler (the test-pattern
  # camera, 0.4+; an older release has none and gets no handler at all).
  pipelines=virtual
  grep -q "'virtual'" "$src/meson_options.txt" || pipelines=
  # Options that one release has and another lacks are passed only when the
  # release knows them.
  opts=""
  for o in cam gstreamer documentation pycamera lc-compliance qcam tracing v4l2 \
           android libdw libunwind softisp-gpu apps-output-dng cam-output-kms \
           cam-output-sdl2 cam-jpeg rpi-awb-nn; do
    if grep -q "^option('$o'" "$src/meson_options.txt"; then
      if grep -A1 "^option('$o'" "$src/meson_options.txt" | grep -q boolean; then
        opts="$opts -D$o=false"
      else
        opts="$opts -D$o=disabled"
      fi
    fi
  done
  # shellcheck disable=SC2086 # $opts is a word list
  meson setup "$dest.tmp/build" "$src" --wrap-mode=nodownload --buildtype=plain \
    -Dpipelines="$pipelines" -Dipas= -Dtest=false $opts \
    --prefix="$dest/inst" --libdir=lib
  nice -n 10 ninja -j "$jobs" -C "$dest.tmp/build"
  # install into the final prefix: the .pc files name it
  ninja -C "$dest.tmp/build" install
  # The virtual pipeline handler lists its test-pattern cameras only with a
  # virtual.yaml (upstream installs the example under another name): list
  # them, so that the port's tests reach configure() on a real libcamera.
  # LIBCAMERA_PIPELINES_MATCH_LIST picks or excludes them at run time.
  vdir=$dest/inst/share/libcamera/pipeline/virtual
  if [ -f "$vdir/virtual.yaml.example" ]; then
    cp "$vdir/virtual.yaml.example" "$vdir/virtual.yaml"
  fi
} >"$log" 2>&1 || {
  echo "libcamera-build: $name failed; last lines of $log:" >&2
  tail -n 30 "$log" >&2
  exit 1
}
rm -rf "$dest.tmp"
echo "$(($(date +%s) - start)) s" >"$dest/.done"
echo "libcamera-build: $name built in $(cat "$dest/.done")" >&2
pcdir
