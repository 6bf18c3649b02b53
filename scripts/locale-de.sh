#!/bin/sh
# make deps: the comma-decimal locale tests/unit/test_locale.c runs under
# (de_DE.UTF-8), generated from Debian's locales package when missing.
set -eu
have() { locale -a 2>/dev/null | grep -qix 'de_DE.utf-\{0,1\}8'; }
have && exit 0
if [ "$(id -u)" != 0 ]; then
  echo "deps: no de_DE.UTF-8 locale; as root: localedef -i de_DE -c -f UTF-8 de_DE.UTF-8" >&2; exit 1
fi
echo "deps: generating the de_DE.UTF-8 locale" >&2
localedef -i de_DE -c -f UTF-8 de_DE.UTF-8
have
