#!/usr/bin/python3
"""Emulate depth tiles centred in the border band without touching the core
(docs/accuracy.md, "what limits accuracy", #9): after eval/run.py, pad each
development case's coded frame by P px on every side with a fill that holds
no lobe pair (the local mean: a reflect-padded copy blurred with a Gaussian of
sd P/2, only in the pad), run dhpsf at the ours256 options on the padded
frame and crop its depth back. The padded frame's tile grid holds the
frame's own tiles (the same windows, the same estimates) and tiles centred
P, P-64, ... px further out: P = 64 puts centres at M/4 from the edge, P =
128 also on the edge. Scores within ±2 mm in the inner region and the
border band (eval/limits.py) against the frame's own ours256 run.

    /usr/bin/python3 eval/border_pad.py OUT_DIR P [CASE,...]
"""
import os
import subprocess
import sys

import numpy as np
from scipy import ndimage

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run import DHPSF, OPTIONS, masks, read_cases, read_img, read_pfm  # noqa: E402

M, STEP = 256, 64


def fill(plane, p):
    big = np.pad(plane, p, mode="reflect")
    blur = ndimage.gaussian_filter(big, p / 2.0, mode="reflect")
    out = blur.copy()
    out[p:-p, p:-p] = plane
    return out


def pad(img, p, bayer):
    if img.ndim == 3:
        return np.stack([pad(img[..., c], p, False) for c in range(img.shape[2])], axis=-1)
    if not bayer:
        return fill(img, p)
    h, w = img.shape
    out = np.zeros((h + 2 * p, w + 2 * p))
    for dy in (0, 1):
        for dx in (0, 1):
            out[dy::2, dx::2] = fill(img[dy::2, dx::2], p // 2)
    return out


def write_pnm(path, a, mv):
    a = np.clip(np.rint(a), 0, mv).astype(">u2" if mv > 255 else "u1")
    with open(path, "wb") as f:
        f.write(b"%s\n%d %d\n%d\n" % (b"P6" if a.ndim == 3 else b"P5", a.shape[1], a.shape[0], int(mv)))
        f.write(a.tobytes())


def main():
    out, p = sys.argv[1], int(sys.argv[2])
    only = set(sys.argv[3].split(",")) if len(sys.argv) > 3 else None
    agree = {}
    for line in open(os.path.join(out, "agree.txt")):
        f = line.split()
        agree[f[0]] = (f[1], f[2], f[3:])
    print("| case | cov base→pad | ±2 all base→pad | inner base→pad | border base→pad | prec base→pad | flat rej base→pad |")
    print("|---|---|---|---|---|---|---|")
    tot = {}
    for c in read_cases():
        if c["split"] != "dev" or (only and c["id"] not in only) or c["id"] not in agree:
            continue
        inp, cal, extra = agree[c["id"]]
        img, mv = read_img(inp)
        d = os.path.join(out, c["id"])
        ext = ".ppm" if img.ndim == 3 else ".pgm"
        pin = os.path.join(d, "pad%d%s" % (p, ext))
        write_pnm(pin, pad(img, p, bool(extra)), mv)
        dp = os.path.join(d, "pad%d.depth.pfm" % p)
        subprocess.run([DHPSF, "--calib", cal, "--in", pin, "--depth-only", "--depth", dp] + OPTIONS["ours256"] + extra,
                       check=True, stdout=subprocess.DEVNULL)
        sc = os.path.join(d, "scene")
        truth, textured, flat = masks(sc, STEP)
        h, w = truth.shape
        inner = np.zeros_like(textured)
        inner[M // 2:h - M // 2, M // 2:w - M // 2] = True
        row = []
        for name, z in (("base", read_pfm(os.path.join(d, "ours256.depth.pfm"))),
                        ("pad", read_pfm(dp)[p:p + h, p:p + w])):
            v = np.isfinite(z)
            ok = v & (np.abs(z - truth) <= 2)
            s = {"t": (textured).sum(), "v": (v & textured).sum(), "ok": (ok & textured).sum(),
                 "ti": (textured & inner).sum(), "oki": (ok & textured & inner).sum(),
                 "tb": (textured & ~inner).sum(), "okb": (ok & textured & ~inner).sum(),
                 "f": flat.sum(), "fr": (flat & ~v).sum()}
            a = tot.setdefault(name, {})
            for k, x in s.items():
                a[k] = a.get(k, 0) + int(x)
            row.append(s)
        q = lambda a, b: "%.1f" % (100.0 * a / b) if b else "-"
        b, n = row
        print("| %s | %s → %s | %s → %s | %s → %s | %s → %s | %s → %s | %s → %s |" % (
            c["id"], q(b["v"], b["t"]), q(n["v"], n["t"]), q(b["ok"], b["t"]), q(n["ok"], n["t"]),
            q(b["oki"], b["ti"]), q(n["oki"], n["ti"]), q(b["okb"], b["tb"]), q(n["okb"], n["tb"]),
            q(b["ok"], b["v"]), q(n["ok"], n["v"]), q(b["fr"], b["f"]), q(n["fr"], n["f"])))
    b, n = tot["base"], tot["pad"]
    q = lambda a, bb: "%.1f" % (100.0 * a / bb) if bb else "-"
    print("| pooled | %s → %s | %s → %s | %s → %s | %s → %s | %s → %s | %s → %s |" % (
        q(b["v"], b["t"]), q(n["v"], n["t"]), q(b["ok"], b["t"]), q(n["ok"], n["t"]),
        q(b["oki"], b["ti"]), q(n["oki"], n["ti"]), q(b["okb"], b["tb"]), q(n["okb"], n["tb"]),
        q(b["ok"], b["v"]), q(n["ok"], n["v"]), q(b["fr"], b["f"]), q(n["fr"], n["f"])))


if __name__ == "__main__":
    main()
