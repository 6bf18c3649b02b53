#!/bin/sh
# make eval's benchmark (eval/run.py; docs/accuracy.md):
#   B=build sh scripts/eval.sh [--cases c00,c04] [--sets ours256,paper256] [--out out/eval]
exec "${EVAL_PY:-/usr/bin/python3}" "$(dirname "$0")/../eval/run.py" "$@"
