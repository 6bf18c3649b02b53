#!/usr/bin/python3
"""What limits depth within ±2 mm (docs/accuracy.md, "what limits accuracy"):
after make eval, split the textured pixels of each split into the inner
region (at least M/2 px from every frame edge, where a pixel lies between
tile centres) and the border band (where the core holds the outermost
tile's depth until border tiles were estimated), and score beside ours and
the paper's method the tile oracles of eval/run.py (oracle_depth, the one
definition): every tile of the core's grid given the Hann-weighted median
of the truth under its window's part inside the frame (the dominant
surface, make eval's oracle256) or its Hann-weighted mean (what a window
that averages across a jump would read), interpolated as the core does.

    /usr/bin/python3 eval/limits.py [out/eval]

The cases are those of OUT/results.json (eval/cases.txt or another case
file of eval/cases.py, any frame size).
"""
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run import masks, oracle_depth, read_pfm  # noqa: E402

M, STEP = 256, 64


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/eval"
    with open(os.path.join(out, "results.json")) as f:
        cases = json.load(f)["cases"]
    print("| split | textured px in the inner region | oracle (median): all / inner / border | "
          "oracle (mean): all / inner / border | ours256: inner / border | paper256: inner / border |")
    print("|---|---|---|---|---|---|")
    for split in ("held", "dev"):
        n = {"t": 0, "i": 0}
        good = {}
        sel = [c for c in cases if c["split"] == split]
        if not sel:
            continue
        for c in sel:
            sc = os.path.join(out, c["id"], "scene")
            truth, textured, _ = masks(sc, STEP)
            h, w = truth.shape
            inner = np.zeros_like(textured)
            inner[M // 2:h - M // 2, M // 2:w - M // 2] = True
            n["t"] += int(textured.sum())
            n["i"] += int((textured & inner).sum())
            zs = {"median": oracle_depth(truth, M, STEP, "median"), "mean": oracle_depth(truth, M, STEP, "mean")}
            for s in ("ours256", "paper256"):
                zs[s] = read_pfm(os.path.join(out, c["id"], s + ".depth.pfm"))
            for k, z in zs.items():
                ok = np.isfinite(z) & (np.abs(z - truth) <= 2) & textured
                a = good.setdefault(k, [0, 0])
                a[0] += int((ok & inner).sum())
                a[1] += int((ok & ~inner).sum())
        t, i = n["t"], n["i"]
        pc = lambda a, b: "%.1f" % (100.0 * a / b) if b else "-"
        o, u, s, p = good["median"], good["mean"], good["ours256"], good["paper256"]
        print("| %s | %s%% | %s / %s / %s %% | %s / %s / %s %% | %s / %s %% | %s / %s %% |" % (
            split, pc(i, t), pc(o[0] + o[1], t), pc(o[0], i), pc(o[1], t - i),
            pc(u[0] + u[1], t), pc(u[0], i), pc(u[1], t - i),
            pc(s[0], i), pc(s[1], t - i), pc(p[0], i), pc(p[1], t - i)))


if __name__ == "__main__":
    main()
