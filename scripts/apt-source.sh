#!/bin/sh
# Shared by the fetch-*.sh scripts: `apt-get source PACKAGE` into DIR, first
# enabling deb-src if the machine has none (derived from the existing apt
# sources: same URIs, suites and keys). Usage: scripts/apt-source.sh PACKAGE DIR
set -eu
pkg=$1
dir=$2
if ! command -v apt-get >/dev/null 2>&1; then
  echo "apt-source: no apt-get here" >&2; exit 1
fi
sudo=""
if [ "$(id -u)" != 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo=sudo; else
    echo "apt-source: need root to enable deb-src (or provide the $pkg source yourself)" >&2; exit 1; fi
fi
have_src() {
  grep -rqsE '^(Types:.*deb-src|deb-src )' /etc/apt/sources.list /etc/apt/sources.list.d/ 2>/dev/null
}
if ! have_src; then
  echo "apt-source: enabling deb-src (derived from the existing apt sources)" >&2
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    grep -q 'debian' "$f" || continue
    sed -e 's/^Types: deb$/Types: deb-src/' "$f" | $sudo tee /etc/apt/sources.list.d/dhpsf-deb-src.sources >/dev/null
    break
  done
  if [ -f /etc/apt/sources.list ] && ! have_src; then
    sed -n -e 's/^deb \(.*debian.*\)/deb-src \1/p' /etc/apt/sources.list | $sudo tee /etc/apt/sources.list.d/dhpsf-deb-src.list >/dev/null
  fi
  $sudo apt-get update -qq
fi
command -v dpkg-source >/dev/null 2>&1 || $sudo env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq dpkg-dev
mkdir -p "$dir"
( cd "$dir" && apt-get source -qq "$pkg" >/dev/null 2>&1 ) || {
  ( cd "$dir" && $sudo apt-get update -qq && apt-get source -qq "$pkg" ) ; }
