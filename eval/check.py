#!/usr/bin/python3
"""Bounds on a benchmark run (tests/eval_test.sh, part of make check).

    eval/check.py RESULTS.json CASE:SET:KEY>=VALUE ...

KEY is a field of eval/run.py's per-case result (coverage, within2,
precision2, rmse, flat_reject, psnr_coded, psnr_restored, gain), or
"gain_vs_paper" (restored PSNR of SET minus the paper's on the same case).
Prints one ok/FAIL line per bound; exit 1 if any fails.
"""
import json
import re
import sys


def main():
    with open(sys.argv[1]) as f:
        res = json.load(f)["results"]
    fails = 0
    for spec in sys.argv[2:]:
        m = re.fullmatch(r"(\w+):(\w+):(\w+)(>=|<=)(-?[0-9.]+)", spec)
        if not m:
            sys.exit("check: bad bound " + spec)
        case, s, key, op, bound = m.group(1), m.group(2), m.group(3), m.group(4), float(m.group(5))
        r = res[case][s]
        v = r["psnr_restored"] - res[case]["paper256"]["psnr_restored"] if key == "gain_vs_paper" else r[key]
        ok = v == v and (v >= bound if op == ">=" else v <= bound)
        print("%s %s %s %s = %.4g (%s %g)" % ("ok  " if ok else "FAIL", case, s, key, v, op, bound))
        fails += not ok
    sys.exit(1 if fails else 0)


if __name__ == "__main__":
    main()
