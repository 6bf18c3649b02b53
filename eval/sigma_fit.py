#!/usr/bin/python3
"""The constants of the error bar (src/sigma.c), fitted on the DEVELOPMENT
cases of eval/cases.txt only (the held-out third is never read here).

    B=build /usr/bin/python3 eval/sigma_fit.py [--out out/sigfit] [--cases c00,c04]
    B=build /usr/bin/python3 eval/sigma_fit.py --sweep [--out out/sigfit]

--pixel (after a fit run made the scenes in --out): stage 2, per pixel. The
default build's dhpsf with no σ limit on the same scenes; the tile model's
σ turned into sqrt((λ·σ)² + FLOOR_MM²) with λ and FLOOR_MM chosen so that
every tenth of the pixels by σ holds 95 % within ±2σ as nearly as it can
(least squares over the ten shares): the tile fit is made against the tile's
dominant surface, a pixel sees the interpolation and the hypotheses too.
Prints λ (multiplies K_PEAK, FLOOR_DEG and K_NB) and FLOOR_MM.

--sweep (after a fit run made the scenes in --out): the default build's
dhpsf on the same development scenes at the defaults but for the settings
swept (max_sigma_mm, conf_min, median), scored per pixel as make eval does;
prints pooled within ±2 mm, coverage, precision and the share of valid
pixels within ±2σ, to choose the defaults on (docs/accuracy.md).

1. Builds the CLI with -DDHPSF_SIGMA_RAW=1 into $B/sigfit: every tile then
   carries, in its sigma_mm, the locus peak's raw angular spread (degrees:
   57.3·spread/(curvature·2p), cepstrum.c) and no σ limit applies.
2. Simulates each development case with run.py's scene code (the same
   scenes make eval scores) and runs that CLI at the defaults with
   --median 1 (raw tile depths, as sigma.c's neighbour term sees them).
3. Per valid tile: the parts of the model,
       σ_z² = |dz/dθ|²·((K_PEAK·s)² + (K_CONF/max(conf, 0.25))² + FLOOR_DEG²) + (K_NB·d)²
   with s the raw spread, |dz/dθ| the calibration table's slope at θ and d
   the tile's distance off the plane of its best opposite pair of valid
   neighbours (sigma.c's off_plane), against the true depth of the tile (the
   Hann-weighted median of the truth under its window: the dominant surface).
4. Fits the four constants by a clipped Gaussian likelihood (an error beyond
   3σ counts as 3σ, so that a wrong peak does not inflate every bar), then
   scales them together so that 95 % of the tiles within max_sigma_mm lie
   within ±2σ. Prints the constants for src/sigma.c.
"""
import math
import os
import subprocess
import sys

import numpy as np
from scipy import optimize

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run  # noqa: E402  (eval/run.py: scenes, calibrations, masks)

CONF_FLOOR = 0.25
MAX_SIGMA = 8.0   # the limit when src/sigma.c's constants were fitted (the sweep then chose 12)


def cal_table(path):
    z, th = [], []
    with open(path) as f:
        inside = False
        for line in f:
            t = line.split()
            if not t or t[0].startswith("#"):
                continue
            if t[0] == "samples":
                inside = True
                continue
            if t[0] == "end":
                break
            if inside:
                z.append(float(t[0]))
                th.append(float(t[1]))
    return np.array(z), np.array(th)


def slope_at(theta, z, th):
    """|dz/dθ| at θ (unwrapped into the table's range) as lookup.c: each sample's slope is the
    chord over its two neighbours, interpolated linearly in θ between samples."""
    lo, hi = min(th[0], th[-1]), max(th[0], th[-1])
    t = theta
    while t < lo:
        t += 180.0
    while t - 180.0 >= lo:
        t -= 180.0
    if t > hi:
        return float("nan")
    o = np.argsort(th)
    ths, zs = th[o], z[o]
    k = min(max(int(np.searchsorted(ths, t)) - 1, 0), len(ths) - 2)
    n = len(ths)

    def at(i):
        a, b = max(i - 1, 0), min(i + 1, n - 1)
        return abs((zs[b] - zs[a]) / (ths[b] - ths[a]))
    f = min(max((t - ths[k]) / (ths[k + 1] - ths[k]), 0.0), 1.0)
    return at(k) + f * (at(k + 1) - at(k))


def read_tiles(path):
    rows = []
    with open(path) as f:
        next(f)
        for line in f:
            p = line.strip().split(",")
            rows.append([float(v) if v not in ("", "nan") else float("nan") for v in p[:8]])
    a = np.array(rows)
    nr, nc = int(a[:, 0].max()) + 1, int(a[:, 1].max()) + 1
    g = {}
    for k, name in enumerate(("row", "col", "theta", "p", "conf", "z", "valid", "s")):
        g[name] = a[:, k].reshape(nr, nc)
    return g


def off_plane(g):
    """sigma.c's neighbour term on the raw grid."""
    z, v = g["z"], g["valid"] > 0
    nr, nc = z.shape
    d = np.zeros_like(z)
    offs = [(0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1)]
    for r in range(nr):
        for c in range(nc):
            if not v[r, c]:
                continue
            nb = []
            for dr, dc in offs:
                rr, cc = r + dr, c + dc
                nb.append(z[rr, cc] if 0 <= rr < nr and 0 <= cc < nc and v[rr, cc] else None)
            pairs = [abs(z[r, c] - 0.5 * (nb[i] + nb[i + 4])) for i in range(4)
                     if nb[i] is not None and nb[i + 4] is not None]
            singles = [abs(z[r, c] - q) for q in nb if q is not None]
            d[r, c] = min(pairs) if pairs else (min(singles) if singles else 0.0)
    return d


def tile_truth(truth, nr, nc, m, step):
    h, w = truth.shape
    e = -(-(m // 4) // step)
    win1 = 0.5 * (1 - np.cos(2 * np.pi * np.arange(m) / (m - 1)))
    out = np.full((nr, nc), np.nan)
    for r in range(nr):
        for c in range(nc):
            y0, x0 = (r - e) * step, (c - e) * step
            ys, xs = slice(max(0, y0), min(h, y0 + m)), slice(max(0, x0), min(w, x0 + m))
            if ys.stop <= ys.start or xs.stop <= xs.start:
                continue
            ww = np.outer(win1[ys.start - y0:ys.stop - y0], win1[xs.start - x0:xs.stop - x0])
            out[r, c] = run.weighted_median(truth[ys, xs].reshape(-1), ww.reshape(-1))
    return out


def model(k, s, conf, slope, d):
    kp, kc, fl, kn = k
    th2 = (kp * s) ** 2 + (kc / np.maximum(conf, CONF_FLOOR)) ** 2 + fl ** 2
    return np.sqrt(slope ** 2 * th2 + (kn * d) ** 2)


# the criterion, fixed before the sweep was read: the smallest max_sigma_mm
# whose pooled within ±2 mm is within one point of the best setting's
SWEEP = [
    ("median 3, max_sigma none", ["--median", "3", "--max-sigma", "none"]),
    ("median 1, max_sigma none", ["--median", "1", "--max-sigma", "none"]),
    ("median 1, max_sigma 3", ["--median", "1", "--max-sigma", "3"]),
    ("median 1, max_sigma 4", ["--median", "1", "--max-sigma", "4"]),
    ("median 1, max_sigma 5", ["--median", "1", "--max-sigma", "5"]),
    ("median 1, max_sigma 6", ["--median", "1", "--max-sigma", "6"]),
    ("median 1, max_sigma 7", ["--median", "1", "--max-sigma", "7"]),
    ("median 1, max_sigma 8", ["--median", "1", "--max-sigma", "8"]),
    ("median 1, max_sigma 10", ["--median", "1", "--max-sigma", "10"]),
    ("median 1, max_sigma 12", ["--median", "1", "--max-sigma", "12"]),
    ("median 1, max_sigma 8, conf none", ["--median", "1", "--max-sigma", "8", "--conf-min", "none"]),
]


def sweep(out, cases, settings):
    tot = {name: [0, 0, 0, 0, 0] for name, _ in settings}   # textured, valid, within 2 mm, within 2σ, σ ≤ 2 mm
    tag = os.environ.get("SWEEP_TAG", "")   # another binary's sweep beside this one (DHPSF_BIN)
    logf = os.path.join(out, tag + "sweep.log")
    open(logf, "w").close()
    for c in cases:
        d = os.path.join(out, c["id"])
        sc = os.path.join(d, "scene")
        cd = os.path.join(out, "el%s_cal%d" % (c["element"], c["cal_step"]))
        calf = cd + ("/grey.txt" if c["colour"] == "grey" else "/rgb.txt")
        inp = os.path.join(sc, "coded.ppm" if c["colour"] == "rgb" else "coded.pgm")
        truth, textured, _ = run.masks(sc, 64)
        for name, opts in settings:
            cmd = [os.environ.get("DHPSF_BIN", run.DHPSF), "--calib", calf, "--in", inp, "--tile", "256", "--q", "4", "--depth-only",
                   "--depth", os.path.join(d, tag + "sw.depth.pfm"), "--sigma", os.path.join(d, tag + "sw.sigma.pfm")] + opts
            if c["colour"] == "bayer":
                cmd += ["--bayer", "RGGB"]
            run.run(cmd, logf)
            z = run.read_pfm(os.path.join(d, tag + "sw.depth.pfm"))
            sg = run.read_pfm(os.path.join(d, tag + "sw.sigma.pfm"))
            err = np.abs(z - truth)
            vt = np.isfinite(z) & textured
            t = tot[name]
            t[0] += int(textured.sum()); t[1] += int(vt.sum()); t[2] += int((vt & (err <= 2)).sum())
            t[3] += int((vt & (err <= 2 * sg)).sum())
    print("| setting (development cases, pooled) | within ±2 mm % | coverage % | precision ±2 mm % | within ±2σ % |")
    print("|---|---|---|---|---|")
    for name, _ in settings:
        t = tot[name]
        print("| %s | %.1f | %.1f | %.1f | %.1f |" % (name, 100 * t[2] / t[0], 100 * t[1] / t[0],
                                                  100 * t[2] / max(1, t[1]), 100 * t[3] / max(1, t[1])))


def pixel_fit(out, cases):
    logf = os.path.join(out, "pixel.log")
    open(logf, "w").close()
    S, E = [], []
    for c in cases:
        d = os.path.join(out, c["id"])
        sc = os.path.join(d, "scene")
        cd = os.path.join(out, "el%s_cal%d" % (c["element"], c["cal_step"]))
        calf = cd + ("/grey.txt" if c["colour"] == "grey" else "/rgb.txt")
        inp = os.path.join(sc, "coded.ppm" if c["colour"] == "rgb" else "coded.pgm")
        truth, textured, _ = run.masks(sc, 64)
        cmd = [run.DHPSF, "--calib", calf, "--in", inp, "--tile", "256", "--q", "4", "--depth-only",
               "--max-sigma", "none", "--depth", os.path.join(d, "px.depth.pfm"),
               "--sigma", os.path.join(d, "px.sigma.pfm")]
        if c["colour"] == "bayer":
            cmd += ["--bayer", "RGGB"]
        run.run(cmd, logf)
        z = run.read_pfm(os.path.join(d, "px.depth.pfm"))
        sg = run.read_pfm(os.path.join(d, "px.sigma.pfm"))
        vt = np.isfinite(z) & textured & np.isfinite(sg)
        # every 7th pixel: neighbours are not independent anyway
        S.append(sg[vt][::7]); E.append(np.abs(z - truth)[vt][::7])
    S, E = np.concatenate(S), np.concatenate(E)
    edges = np.quantile(S, np.linspace(0, 1, 11))
    idx = np.clip(np.searchsorted(edges, S, side="right") - 1, 0, 9)

    def shares(lam, fl):
        sg = np.sqrt((lam * S) ** 2 + fl ** 2)
        inside = E <= 2 * sg
        return np.array([inside[idx == k].mean() for k in range(10)])

    best = None
    for lam in np.arange(0.2, 1.61, 0.02):
        for fl in np.arange(0.0, 3.01, 0.05):
            v = float(np.sum((shares(lam, fl) - 0.95) ** 2))
            if best is None or v < best[0]:
                best = (v, lam, fl)
    _, lam, fl = best
    print("pixels: %d (every 7th valid textured pixel of %d development cases)" % (len(S), len(cases)))
    print("tenths of the pixels by sigma, share within 2 sigma before: %s" %
          " ".join("%.2f" % v for v in shares(1.0, 0.0)))
    print("after (lambda %.2f, FLOOR_MM %.2f):                      %s" %
          (lam, fl, " ".join("%.2f" % v for v in shares(lam, fl))))
    print("multiply K_PEAK, FLOOR_DEG, K_NB by %.2f; #define FLOOR_MM %.2f" % (lam, fl))


def main():
    args = sys.argv[1:]
    out, only, do_sweep, do_pixel = "out/sigfit", None, False, False
    i = 0
    while i < len(args):
        if args[i] == "--out":
            out = args[i + 1]; i += 1
        elif args[i] == "--cases":
            only = set(args[i + 1].split(",")); i += 1
        elif args[i] == "--sweep":
            do_sweep = True
        elif args[i] == "--pixel":
            do_pixel = True
        else:
            sys.exit(__doc__)
        i += 1
    if do_sweep or do_pixel:
        cases = [c for c in run.read_cases() if c["split"] == "dev" and (only is None or c["id"] in only)]
        if do_pixel:
            pixel_fit(out, cases)
        if do_sweep:
            sweep(out, cases, SWEEP)
        return
    B = run.B
    fitb = os.path.join(B, "sigfit")
    subprocess.run(["make", "--no-print-directory", "B=" + fitb, "CFLAGS=-O2 -g -DDHPSF_SIGMA_RAW=1",
                    os.path.join(fitb, "dhpsf")], check=True, stdout=subprocess.DEVNULL)
    cases = [c for c in run.read_cases() if c["split"] == "dev" and (only is None or c["id"] in only)]
    os.makedirs(out, exist_ok=True)
    logf = os.path.join(out, "log")
    open(logf, "w").close()
    tex = run.textures()
    need = sorted({(c["element"], c["cal_step"]) for c in cases})
    cals = run.calibrations(out, sorted({e for e, _ in need}), sorted({s for _, s in need}), logf)
    S, C, SL, D, E = [], [], [], [], []
    m, step = 256, 64
    for c in cases:
        run.log("sigma_fit: %s %s %s" % (c["id"], c["texture"], c["shape"]))
        d = os.path.join(out, c["id"])
        sc = os.path.join(d, "scene")
        # the scene exactly as make eval simulates it (run_case with no method sets)
        run.run_case(c, cals, tex, out, logf, [])
        cal = cals[(c["element"], c["cal_step"])]
        calf = cal["grey"] if c["colour"] == "grey" else cal["rgb"]
        inp = os.path.join(sc, "coded.ppm" if c["colour"] == "rgb" else "coded.pgm")
        csv = os.path.join(d, "raw.tiles.csv")
        cmd = [os.path.join(fitb, "dhpsf"), "--calib", calf, "--in", inp, "--tile", str(m), "--q", "4",
               "--median", "1", "--tiles", csv]
        if c["colour"] == "bayer":
            cmd += ["--bayer", "RGGB"]
        run.run(cmd, logf)
        g = read_tiles(csv)
        truth = run.read_pfm(os.path.join(sc, "truth_depth.pfm"))
        tt = tile_truth(truth, g["z"].shape[0], g["z"].shape[1], m, step)
        zc, thc = cal_table(calf)
        dd = off_plane(g)
        v = (g["valid"] > 0) & np.isfinite(g["s"]) & np.isfinite(tt)
        for r, q in zip(*np.nonzero(v)):
            sl = slope_at(g["theta"][r, q], zc, thc)
            if not math.isfinite(sl):
                continue
            S.append(g["s"][r, q]); C.append(g["conf"][r, q]); SL.append(sl); D.append(dd[r, q])
            E.append(abs(g["z"][r, q] - tt[r, q]))
    S, C, SL, D, E = map(np.array, (S, C, SL, D, E))
    S = np.minimum(S, 1e3)
    print("tiles: %d valid on %d development cases; raw spread s: median %.3g deg; |error| median %.3g mm, "
          "share > 2 mm %.1f %%" % (len(E), len(cases), np.median(S), np.median(E), 100 * np.mean(E > 2)))

    def nll(lk):
        sig = np.maximum(model(np.exp(lk), S, C, SL, D), 1e-3)
        r = np.minimum(E / sig, 3.0)
        return float(np.sum(np.log(sig) + 0.5 * r * r))

    best = None
    for start in ([0, -1, -1, 0], [1, -3, -2, -1], [-1, 0, 0, 1]):
        res = optimize.minimize(nll, np.array(start, float), method="Nelder-Mead",
                                options={"maxiter": 4000, "xatol": 1e-4, "fatol": 1e-6})
        if best is None or res.fun < best.fun:
            best = res
    k = np.exp(best.x)
    # one common scale: 95 % of the tiles the limit keeps within ±2σ
    lam = 1.0
    for _ in range(60):
        sig = model(k * lam, S, C, SL, D)
        keep = sig <= MAX_SIGMA
        cov = float(np.mean(E[keep] <= 2 * sig[keep])) if keep.any() else 1.0
        lam *= 1.02 if cov < 0.95 else (0.99 if cov > 0.955 else 1.0)
    k = k * lam
    sig = model(k, S, C, SL, D)
    keep = sig <= MAX_SIGMA
    print("likelihood fit (clipped at 3 sigma), then x%.3f for 95 %% coverage of the kept tiles" % lam)
    print("#define K_PEAK %.3g" % k[0])
    print("#define K_CONF %.3g" % k[1])
    print("#define FLOOR_DEG %.3g" % k[2])
    print("#define K_NB %.3g" % k[3])
    print("tiles with sigma <= %.3g mm: %.1f %%, of them within 2 sigma %.1f %%, within 2 mm %.1f %%; "
          "median sigma %.3g mm" % (MAX_SIGMA, 100 * keep.mean(), 100 * np.mean(E[keep] <= 2 * sig[keep]),
                                    100 * np.mean(E[keep] <= 2), np.median(sig[keep])))
    for a, b in zip([0, 0.25, 0.5, 1, 2, 4], [0.25, 0.5, 1, 2, 4, 1e9]):
        mm = (sig >= a) & (sig < b)
        if mm.any():
            print("  sigma %g..%g mm: %d tiles, within 2 sigma %.1f %%, RMS error %.3g mm" %
                  (a, b, mm.sum(), 100 * np.mean(E[mm] <= 2 * sig[mm]), np.sqrt(np.mean(E[mm] ** 2))))


if __name__ == "__main__":
    main()
