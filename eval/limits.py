#!/usr/bin/python3
"""What limits depth within ±2 mm (docs/accuracy.md, "what limits accuracy"):
after make eval, split the textured pixels of each split into the inner
region (at least M/2 px from every frame edge, where a pixel lies between
tile centres) and the border band (where the core holds the outermost
tile's depth until border tiles were estimated), and score beside ours and
the paper's method an oracle: every tile's depth exact (the Hann-weighted
mean truth under its window's part inside the frame), on the core's grid
(border tiles centred to within M/4 of the edges), interpolated to pixels as
the core does (bilinear between tile centres, held beyond the outermost).

    /usr/bin/python3 eval/limits.py [out/eval]
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run import masks, read_cases, read_pfm  # noqa: E402

M, STEP = 256, 64


def oracle(truth):
    """Exact tile depths on the core's grid: inner tiles and border tiles
    centred to within M/4 of the edges (their window's part inside the
    frame, Hann-weighted), bilinear between centres, held beyond."""
    h, w = truth.shape
    e = -(-(M // 4) // STEP)
    win1 = 0.5 * (1 - np.cos(2 * np.pi * np.arange(M) / M))

    def origins(n):
        k1 = (n - M) // STEP
        while M // 2 + k1 * STEP < n - 1 - M // 4:  # src/stream.c, dhpsf_axis_setup
            k1 += 1
        return [k * STEP for k in range(-e, k1 + 1)]

    oy, ox = origins(h), origins(w)

    def exact(y0, x0):
        ys, xs = slice(max(0, y0), min(h, y0 + M)), slice(max(0, x0), min(w, x0 + M))
        wy, wx = win1[ys.start - y0:ys.stop - y0], win1[xs.start - x0:xs.stop - x0]
        ww = np.outer(wy, wx)
        return (truth[ys, xs] * ww).sum() / ww.sum()

    t = np.array([[exact(y0, x0) for x0 in ox] for y0 in oy])
    kr, kc = len(oy), len(ox)
    yp = np.clip((np.arange(h) - M / 2 - oy[0]) / STEP, 0, kr - 1)
    xp = np.clip((np.arange(w) - M / 2 - ox[0]) / STEP, 0, kc - 1)
    y0 = np.minimum(np.floor(yp).astype(int), kr - 2)
    x0 = np.minimum(np.floor(xp).astype(int), kc - 2)
    fy, fx = (yp - y0)[:, None], (xp - x0)[None, :]
    return (t[y0][:, x0] * (1 - fy) * (1 - fx) + t[y0][:, x0 + 1] * (1 - fy) * fx +
            t[y0 + 1][:, x0] * fy * (1 - fx) + t[y0 + 1][:, x0 + 1] * fy * fx)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "out/eval"
    print("| split | textured px in the inner region | oracle: all / inner / border | "
          "ours256: inner / border | paper256: inner / border |")
    print("|---|---|---|---|---|")
    for split in ("held", "dev"):
        n = {"t": 0, "i": 0}
        good = {}
        for c in read_cases():
            if c["split"] != split:
                continue
            sc = os.path.join(out, c["id"], "scene")
            truth, textured, _ = masks(sc, STEP)
            h, w = truth.shape
            inner = np.zeros_like(textured)
            inner[M // 2:h - M // 2, M // 2:w - M // 2] = True
            n["t"] += int(textured.sum())
            n["i"] += int((textured & inner).sum())
            zs = {"oracle": oracle(truth)}
            for s in ("ours256", "paper256"):
                zs[s] = read_pfm(os.path.join(out, c["id"], s + ".depth.pfm"))
            for k, z in zs.items():
                ok = np.isfinite(z) & (np.abs(z - truth) <= 2) & textured
                a = good.setdefault(k, [0, 0])
                a[0] += int((ok & inner).sum())
                a[1] += int((ok & ~inner).sum())
        t, i = n["t"], n["i"]
        pc = lambda a, b: "%.1f" % (100.0 * a / b) if b else "-"
        o, s, p = good["oracle"], good["ours256"], good["paper256"]
        print("| %s | %s%% | %s / %s / %s %% | %s / %s %% | %s / %s %% |" % (
            split, pc(i, t), pc(o[0] + o[1], t), pc(o[0], i), pc(o[1], t - i),
            pc(s[0], i), pc(s[1], t - i), pc(p[0], i), pc(p[1], t - i)))


if __name__ == "__main__":
    main()
