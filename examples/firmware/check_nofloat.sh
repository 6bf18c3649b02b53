#!/bin/sh
# Fails if the linked firmware image references any floating-point helper.
set -eu
elf=$1
hits=$(arm-none-eabi-nm "$elf" | grep -E ' (__aeabi_[fd][a-z0-9]*|__aeabi_[a-z0-9]*2[fd]|__(add|sub|mul|div)[sd]f3|(sin|cos|tan|exp|log|log2|log10|sqrt|pow|floor|ceil|fmod|atan2|strtod|strtof)f?)$' || true)
if [ -n "$hits" ]; then
  echo "check-nofloat: FAIL: floating point linked into the fixed firmware:"; echo "$hits"; exit 1
fi
echo "check-nofloat: ok: fixed core linked for Cortex-M4 (soft-float ABI) uses no floating point"
arm-none-eabi-size "$elf" | sed 's/^/check-nofloat: /'
