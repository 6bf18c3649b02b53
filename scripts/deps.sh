#!/bin/sh
# Installs the Debian packages a make target needs, or prints the exact
# command when not root. Usage: scripts/deps.sh PKG...
set -eu
missing=""
for p in "$@"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
[ -z "$missing" ] && exit 0
if [ "$(id -u)" = 0 ]; then
  echo "deps: installing$missing" >&2
  export DEBIAN_FRONTEND=noninteractive
  # several builds may install at once: wait for dpkg's lock instead of failing
  lock='-o DPkg::Lock::Timeout=900'
  apt-get $lock install -y -qq --no-install-recommends $missing >/dev/null 2>&1 || {
    apt-get $lock update -qq && apt-get $lock install -y -qq --no-install-recommends $missing; }
else
  echo "deps: missing packages; run: sudo apt-get install -y --no-install-recommends$missing" >&2
  exit 1
fi
