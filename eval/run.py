#!/usr/bin/python3
"""make eval: depth and restoration on real photographs through three phase
elements, scored per pixel as a user sees it (docs/accuracy.md).

    B=build /usr/bin/python3 eval/run.py [--cases c01,c05] [--sets ours256,paper256] [--out out/eval]
        [--case-file eval/cases1080.txt]

Cases come from eval/cases.txt (640x448; committed, held-out third fixed
before any tuning) or another case file of eval/cases.py (eval/cases1080.txt:
1920x1080, its own held-out third); textures from eval/textures.txt (Debian
data packages). For every
case: simulate the scene with dhpsf-sim, run dhpsf with our defaults at
M = 256 and 128 and with the paper's method at M = 256 (its depth map from
the inner tiles alone, held to the edges: paper_border), and score.

Scoring, per pixel of the full frame (depth to the frame edges counts):
  textured   pixels outside the flat rectangles (grown by 16 px) and outside
             the depth-edge mask: within one tile step (M/q) of a jump of
             > 2 mm between neighbouring truth pixels (a tile straddling a
             jump has no single depth; the mask is the same for every method)
  coverage   share of textured pixels with a depth (NaN = invalid = miss)
  within k   share of textured pixels within ±k mm (invalid = miss)
  precision  share of the valid textured pixels within ±2 mm
  RMSE       over the valid textured pixels
  flat rej.  share of flat pixels (rectangles shrunk by 16 px) left invalid
  PSNR       restored and coded against the all-in-focus image, each after a
             least-squares gain and offset, 16 px margin, peak = maxval
Exit status 1 only when a tool fails.
"""
import json
import math
import os
import subprocess
import sys
import time

import numpy as np
from PIL import Image
from scipy import ndimage

B = os.environ.get("B", "build")
SIM = os.path.join(B, "dhpsf-sim")
CALIB = os.path.join(B, "dhpsf-calib")
DHPSF = os.path.join(B, "dhpsf")
W, H = 640, 448   # the frame of a case file without a size column (eval/cases.txt)
CASES = "eval/cases.txt"

# The three phase elements: the paper's design (dhpsf-sim defaults) and two
# that differ in rotation range, depth range and lobe separation in pixels.
ELEMENTS = {
    "A": {"design": [], "cal": (940, 1060), "scene": (950, 1050),
          "what": "paper: 165 deg over 920..1080 mm, lobes 16.7 px"},
    "B": {"design": ["--rotation", "130", "--range-near", "950", "--range-far", "1060", "--pixel", "1.5"],
          "cal": (950, 1060), "scene": (960, 1050),
          "what": "124 deg over 950..1060 mm, lobes 15.3 px (1.5 um pixels)"},
    "C": {"design": ["--rotation", "150", "--range-near", "930", "--range-far", "1070", "--pixel", "1.1"],
          "cal": (935, 1065), "scene": (945, 1055),
          "what": "145 deg over 930..1070 mm, lobes 21.8 px (1.1 um pixels)"},
}

OPTIONS = {
    "ours256": ["--tile", "256", "--q", "4"],
    # --median 3: the paper's method as scored before our default became 1 (issue 18, the σ model)
    "paper256": ["--tile", "256", "--q", "4", "--median", "3", "--peak", "cog", "--wiener-sigma", "18", "--snr", "33",
                 "--conf-min", "none", "--tex-min", "none", "--max-sigma", "none"],
    "ours128": ["--tile", "128", "--q", "4"],
    # development only (--sets): every tile with a peak, for the confidence curve
    "ungated256": ["--tile", "256", "--q", "4", "--conf-min", "none", "--tex-min", "none", "--max-sigma", "none"],
    # development only (--sets): no σ limit (every tile the other tests pass), for the σ fit
    "nosig256": ["--tile", "256", "--q", "4", "--max-sigma", "none"],
    # development only (--sets): the restoration on the q = 2 grid of the depth tiles (issue #10)
    "rq2_256": ["--tile", "256", "--q", "4", "--restore-q", "2"],
}
# development only (--sets): the texture test's threshold swept (docs/accuracy.md, issue 18)
for _t in ("0.75", "1.25", "1.5", "1.75"):
    OPTIONS["tex%s_256" % _t.replace(".", "")] = ["--tile", "256", "--q", "4", "--tex-min", _t]


def log(msg):
    sys.stderr.write(msg + "\n")
    sys.stderr.flush()


def run(cmd, logf):
    with open(logf, "a") as lf:
        lf.write("$ " + " ".join(cmd) + "\n")
        lf.flush()
        r = subprocess.run(cmd, stdout=lf, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        with open(logf) as lf:
            tail = lf.readlines()[-5:]
        sys.stderr.write("".join(tail))
        sys.exit("eval: failed: " + " ".join(cmd))


# ------------------------------------------------------------ image files

def read_pnm(path):
    im = Image.open(path)
    a = np.asarray(im)
    if a.dtype == np.uint8:
        return a.astype(np.float64), 255.0
    # 16-bit PGM/PPM: PIL gives int32 'I' for grey; read colour ourselves
    return a.astype(np.float64), float(pnm_maxval(path))


def pnm_maxval(path):
    with open(path, "rb") as f:
        toks = []
        while len(toks) < 4:
            line = f.readline()
            if line.startswith(b"#"):
                continue
            toks += line.split()
    return int(toks[3])


def read_ppm16(path):
    with open(path, "rb") as f:
        data = f.read()
    toks, pos = [], 0
    while len(toks) < 4:
        while data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end:end + 1].isspace():
            end += 1
        toks.append(data[pos:end])
        pos = end
    pos += 1
    w, h, mv = int(toks[1]), int(toks[2]), int(toks[3])
    ch = 3 if toks[0] == b"P6" else 1
    dt = ">u2" if mv > 255 else "u1"
    a = np.frombuffer(data, dtype=dt, count=w * h * ch, offset=pos).reshape(h, w, ch) if ch == 3 else \
        np.frombuffer(data, dtype=dt, count=w * h, offset=pos).reshape(h, w)
    return a.astype(np.float64), float(mv)


def read_img(path):
    return read_ppm16(path)


def read_pfm(path):
    with open(path, "rb") as f:
        kind = f.readline().strip()
        dims = f.readline().split()
        while not dims:
            dims = f.readline().split()
        w, h = int(dims[0]), int(dims[1])
        scale = float(f.readline())
        ch = 3 if kind == b"PF" else 1
        a = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4", count=w * h * ch)
    a = a.reshape(h, w, ch) if ch == 3 else a.reshape(h, w)
    return np.flipud(a).astype(np.float64)


def write_pfm(path, a):
    a = np.asarray(a, dtype="<f4")
    with open(path, "wb") as f:
        f.write(b"Pf\n%d %d\n-1.0\n" % (a.shape[1], a.shape[0]))
        f.write(np.flipud(a).tobytes())


# --------------------------------------------------------------- textures

def textures():
    out = {}
    with open("eval/textures.txt") as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                p = line.split()
                out[p[0]] = (p[1], p[2], p[3:] if len(p) > 3 else [])
    return out


def make_texture(name, spec, out_dir, W=W, H=H):
    """The photograph resized to cover W×H and cropped to its centre; PPM for
    colour sources, PGM for grey ones (dhpsf-sim copies grey into colour).
    The scene takes its size from this file."""
    kind, src, extra = spec
    im = Image.open(src)
    if im.mode not in ("L", "RGB"):
        im = im.convert("RGB")
    for e in extra:
        if e.startswith("jpeg="):
            import io
            buf = io.BytesIO()
            im.save(buf, "JPEG", quality=int(e[5:]))
            buf.seek(0)
            im = Image.open(buf)
            im.load()
    s = max(W / im.width, H / im.height)
    if abs(s - 1.0) > 1e-9:
        im = im.resize((max(W, round(im.width * s)), max(H, round(im.height * s))), Image.LANCZOS)
    x0, y0 = (im.width - W) // 2, (im.height - H) // 2
    im = im.crop((x0, y0, x0 + W, y0 + H))
    path = os.path.join(out_dir, name + (".ppm" if im.mode == "RGB" else ".pgm"))
    im.save(path)
    return path


# ----------------------------------------------------------------- shapes

def smooth_surface(seed, corr_px, zn, zf, W=W, H=H):
    """Gaussian-filtered white noise, stretched to fill zn..zf: a smooth
    random surface whose slope grows as corr_px falls."""
    rng = np.random.default_rng(seed)
    a = ndimage.gaussian_filter(rng.standard_normal((H, W)), corr_px, mode="reflect")
    a = (a - a.min()) / (a.max() - a.min())
    return zn + (zf - zn) * a


# Depth span of each shape (mm) on the 640x448 scene, a crop of a full
# sensor: a plane tilted 25 mm across 640 px is 170 mm across the paper's
# 4384 px sensor. Steps use the element's whole scene range (the jumps are
# masked). The span's centre is drawn per case (seed) inside the range.
# A larger frame (eval/cases1080.txt) keeps the depth per pixel and the step
# bands' width in pixels: slants' and the sphere's spans and the number of
# bands grow with the frame (frame_scale), so size is the factor that
# changes, not slope; the smooth surfaces keep span and correlation in px.
SPANS = {"steps": None, "slant-x": 25.0, "slant-y": 25.0, "sphere": 30.0, "smooth-gentle": 12.0,
         "smooth-steep": 40.0}


def frame_scale(shape, W, H):
    """The span's (or the band count's) factor on a W×H frame against
    640x448: the slant's length, the sphere's radius (the short side);
    1 on the 640x448 cases, whose arguments are unchanged by it."""
    return {"steps": W / 640, "slant-x": W / 640, "slant-y": H / 448, "sphere": min(W, H) / 448}.get(shape, 1.0)


def shape_args(shape, seed, zn, zf, d, W=W, H=H):
    """dhpsf-sim scene arguments for the depth map of one case."""
    span = SPANS[shape]
    k = frame_scale(shape, W, H)
    if span is None:
        return ["--shape", "steps", "--bands", str(int(round(3 * k))), "--z-near", str(zn), "--z-far", str(zf)]
    span = min(span * k, zf - zn)
    rng = np.random.default_rng(seed + 7)
    zc = zn + span / 2 + rng.random() * (zf - zn - span)
    lo, hi = zc - span / 2, zc + span / 2
    if shape == "slant-x":
        z = lo + (hi - lo) * (np.arange(W)[None, :] + 0.5) / W * np.ones((H, 1))
    elif shape == "slant-y":
        z = lo + (hi - lo) * (np.arange(H)[:, None] + 0.5) / H * np.ones((1, W))
    elif shape == "sphere":
        return ["--shape", "sphere", "--z-near", "%.1f" % lo, "--z-far", "%.1f" % hi]
    elif shape == "smooth-gentle":
        z = smooth_surface(seed, 90, lo, hi, W, H)
    elif shape == "smooth-steep":
        z = smooth_surface(seed, 40, lo, hi, W, H)
    else:
        sys.exit("eval: unknown shape " + shape)
    p = os.path.join(d, "shape.pfm")
    write_pfm(p, z)
    return ["--shape", p]


# ------------------------------------------------------------ calibration

def calibrations(out, elements, steps, logf):
    cals = {}
    for el in elements:
        e = ELEMENTS[el]
        cgh = os.path.join(out, "el" + el, "cgh.pfm")
        if not os.path.exists(cgh):
            run([SIM, "design", "--out", os.path.dirname(cgh)] + e["design"], logf)
        for st in steps:
            d = os.path.join(out, "el%s_cal%d" % (el, st))
            z0, z1 = e["cal"]
            # simulator outputs are reused from an earlier run into the same
            # directory (make eval starts from an empty one)
            if not os.path.exists(d + "/grey/stack.csv"):
                run([SIM, "stack", "--out", d + "/grey", "--cgh", cgh, "--z0", str(z0), "--z1", str(z1),
                     "--step", str(st)], logf)
            run([CALIB, "--stack", d + "/grey/stack.csv", "--out", d + "/grey.txt"], logf)
            if not os.path.exists(d + "/rgb/channels.csv"):
                run([SIM, "stack", "--out", d + "/rgb", "--cgh", cgh, "--z0", str(z0), "--z1", str(z1),
                     "--step", str(st), "--rgb"], logf)
            run([CALIB, "--stack", d + "/rgb/G/stack.csv", "--out", d + "/green.txt"], logf)
            r = subprocess.run([CALIB, "--stack", d + "/rgb/channels.csv", "--out", d + "/rgb.txt"],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            note = None
            if r.returncode != 0:  # refused per-channel table: green's for all three, said so
                note = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else "refused"
                with open(d + "/green.txt") as a, open(d + "/rgb.txt", "w") as b:
                    b.write(a.read())
            cals[(el, st)] = {"grey": d + "/grey.txt", "green": d + "/green.txt", "rgb": d + "/rgb.txt",
                              "cgh": cgh, "note": note}
    return cals


# ---------------------------------------------------------------- scoring

def fit_psnr(img, ref, peak, margin=16):
    a = img[margin:-margin, margin:-margin].reshape(-1)
    b = ref[margin:-margin, margin:-margin].reshape(-1)
    A = np.stack([a, np.ones_like(a)], 1)
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    mse = np.mean((A @ coef - b) ** 2)
    return 10 * math.log10(peak * peak / mse) if mse > 0 else float("inf")


def masks(sc, step):
    truth = read_pfm(os.path.join(sc, "truth_depth.pfm"))
    jump = np.zeros(truth.shape, bool)
    jump[:, 1:] |= np.abs(np.diff(truth, axis=1)) > 2.0
    jump[1:, :] |= np.abs(np.diff(truth, axis=0)) > 2.0
    edge = ndimage.binary_dilation(jump, iterations=step) if jump.any() else jump
    fp = os.path.join(sc, "flat.pgm")
    if os.path.exists(fp):
        f = np.asarray(Image.open(fp)) > 0
        flat_grown = ndimage.binary_dilation(f, iterations=16)
        flat_core = ndimage.binary_erosion(f, iterations=16)
    else:
        flat_grown = np.zeros(truth.shape, bool)
        flat_core = flat_grown
    return truth, (~edge) & (~flat_grown), flat_core


def score(sc, run_dir, set_name, case, step):
    truth, textured, flat = masks(sc, step)
    z = read_pfm(os.path.join(run_dir, set_name + ".depth.pfm"))
    err = np.abs(z - truth)
    valid = np.isfinite(z)
    nt = max(1, int(textured.sum()))
    vt = valid & textured
    r = {"textured_px": int(textured.sum()), "coverage": vt.sum() / nt}
    for k in (1, 2, 5):
        r["within%d" % k] = (vt & (err <= k)).sum() / nt
    r["precision2"] = (vt & (err <= 2)).sum() / max(1, int(vt.sum())) if vt.any() else float("nan")
    r["rmse"] = float(np.sqrt(np.mean(err[vt] ** 2))) if vt.any() else float("nan")
    r["flat_px"] = int(flat.sum())
    r["flat_reject"] = float((~valid & flat).sum() / flat.sum()) if flat.any() else float("nan")
    colour = case["colour"]
    target, peak = read_img(os.path.join(sc, "allfocus." + ("pgm" if colour == "grey" else "ppm")))
    coded_name = {"grey": "coded.pgm", "rgb": "coded.ppm", "bayer": "coded_demosaic.ppm"}[colour]
    coded, _ = read_img(os.path.join(sc, coded_name))
    rest, _ = read_img(os.path.join(run_dir, set_name + ".restored." + ("pgm" if colour == "grey" else "ppm")))
    if colour == "grey":
        r["psnr_coded"] = fit_psnr(coded, target, peak)
        r["psnr_restored"] = fit_psnr(rest, target, peak)
    else:  # mean over the channels of the per-channel PSNR
        r["psnr_coded"] = float(np.mean([fit_psnr(coded[..., c], target[..., c], peak) for c in range(3)]))
        r["psnr_restored"] = float(np.mean([fit_psnr(rest[..., c], target[..., c], peak) for c in range(3)]))
    r["gain"] = r["psnr_restored"] - r["psnr_coded"]
    r["tiles"] = tile_errors(os.path.join(run_dir, set_name + ".tiles.csv"), truth, step * 4, step)
    sp = os.path.join(run_dir, set_name + ".sigma.pfm")
    if os.path.exists(sp) and not set_name.startswith("paper"):
        r.update(score_sigma(read_pfm(sp), err, vt))
    return r


SIGMA_EDGES = [0, 0.25, 0.5, 0.75, 1, 1.5, 2, 3, 5, 1e9]


def score_sigma(sig, err, vt):
    """The error bar against the true error over the valid textured pixels:
    the share within ±2σ, the median σ, and per σ bin (SIGMA_EDGES) the
    pixel count, the share within ±2σ and the RMS and median |error| (the
    calibration curve)."""
    s, e = sig[vt], err[vt]
    r = {"sigma_px": int(vt.sum())}
    if not vt.any():
        r.update({"sigma_cov2": float("nan"), "sigma_med": float("nan"), "sigma_bins": []})
        return r
    r["sigma_cov2"] = float(np.mean(e <= 2 * s))
    r["sigma_med"] = float(np.median(s))
    bins = []
    for a, b in zip(SIGMA_EDGES[:-1], SIGMA_EDGES[1:]):
        m = (s >= a) & (s < b)
        n = int(m.sum())
        bins.append([a, b, n, float(np.mean(e[m] <= 2 * s[m])) if n else float("nan"),
                     float(np.sqrt(np.mean(e[m] ** 2))) if n else float("nan"),
                     float(np.median(e[m])) if n else float("nan"), float(np.median(s[m])) if n else float("nan")])
    r["sigma_bins"] = bins
    return r


def weighted_median(v, wt):
    """The value at which the cumulative weight reaches half: the dominant
    surface under a window (a mean would average across a jump)."""
    o = np.argsort(v, kind="stable")
    c = np.cumsum(wt[o])
    return float(v[o][np.searchsorted(c, 0.5 * c[-1])])


def oracle_depth(truth, m=256, step=64, stat="median"):
    """Every tile of the core's grid (inner tiles and border tiles centred to
    within M/4 of the edges: src/stream.c, dhpsf_axis_setup) given the true
    depth under its window's part inside the frame, Hann-weighted: the
    weighted median (the dominant surface) or mean; then the core's
    interpolation to pixels (bilinear between tile centres, held beyond the
    outermost)."""
    h, w = truth.shape
    e = -(-(m // 4) // step)
    win1 = 0.5 * (1 - np.cos(2 * np.pi * np.arange(m) / (m - 1)))

    def origins(n):
        k1 = (n - m) // step
        while m // 2 + k1 * step < n - 1 - m // 4:
            k1 += 1
        return [k * step for k in range(-e, k1 + 1)]

    oy, ox = origins(h), origins(w)

    def exact(y0, x0):
        ys, xs = slice(max(0, y0), min(h, y0 + m)), slice(max(0, x0), min(w, x0 + m))
        ww = np.outer(win1[ys.start - y0:ys.stop - y0], win1[xs.start - x0:xs.stop - x0])
        t = truth[ys, xs]
        if stat == "median":
            return weighted_median(t.reshape(-1), ww.reshape(-1))
        return float((t * ww).sum() / ww.sum())

    t = np.array([[exact(y0, x0) for x0 in ox] for y0 in oy])
    kr, kc = len(oy), len(ox)
    yp = np.clip((np.arange(h) - m / 2 - oy[0]) / step, 0, kr - 1)
    xp = np.clip((np.arange(w) - m / 2 - ox[0]) / step, 0, kc - 1)
    y0 = np.minimum(np.floor(yp).astype(int), kr - 2)
    x0 = np.minimum(np.floor(xp).astype(int), kc - 2)
    fy, fx = (yp - y0)[:, None], (xp - x0)[None, :]
    return (t[y0][:, x0] * (1 - fy) * (1 - fx) + t[y0][:, x0 + 1] * (1 - fy) * fx +
            t[y0 + 1][:, x0] * fy * (1 - fx) + t[y0 + 1][:, x0 + 1] * fy * fx)


def score_oracle(sc, m=256, step=64):
    """The ceiling of a tile estimator on the core's grid: the dominant-surface
    oracle (oracle_depth, median) scored like a method (textured pixels
    within ±2 mm; it is valid everywhere)."""
    truth, textured, _ = masks(sc, step)
    z = oracle_depth(truth, m, step, "median")
    nt = max(1, int(textured.sum()))
    return {"textured_px": int(textured.sum()), "within2": float((textured & (np.abs(z - truth) <= 2)).sum() / nt)}


def tile_errors(csv_path, truth, m, step):
    """(conf, |error| mm, valid, window crosses a depth jump) per depth tile,
    against the Hann-weighted mean truth under its window (the confidence
    curve)."""
    w = np.hanning(m + 2)[1:-1] if False else 0.5 * (1 - np.cos(2 * np.pi * np.arange(m) / (m - 1)))
    win = np.outer(w, w)
    e = -(-(m // 4) // step)  # the grid's border tiles before column/row 0 of the frame (docs/api.md)
    out = []
    with open(csv_path) as f:
        next(f)
        for line in f:
            row, col, th, p, conf, z, valid = line.strip().split(",")[:7]
            y0, x0 = (int(row) - e) * step, (int(col) - e) * step
            if y0 < 0 or x0 < 0:
                continue  # border tiles: the curve is over tiles inside the frame
            t = truth[y0:y0 + m, x0:x0 + m]
            if t.shape != (m, m):
                continue
            ref = float((t * win).sum() / win.sum())
            zf = float(z) if z not in ("", "nan") else float("nan")
            jump = bool((np.abs(np.diff(t, axis=0)) > 2).any() or (np.abs(np.diff(t, axis=1)) > 2).any())
            out.append((float(conf) if conf not in ("", "nan") else 0.0,
                        abs(zf - ref) if math.isfinite(zf) else float("nan"), int(valid), jump))
    return out


# ------------------------------------------------------------------- main

def read_cases(path=CASES):
    """A case file of eval/cases.py; its optional 13th column is the frame
    size WxH (640x448 without it)."""
    cases = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            p = line.split()
            w, h = (int(v) for v in p[12].split("x")) if len(p) > 12 else (W, H)
            cases.append({"id": p[0], "split": p[1], "texture": p[2], "shape": p[3], "element": p[4],
                          "cal_step": int(p[5]), "photons": float(p[6]), "read": float(p[7]),
                          "bits": int(p[8]), "colour": p[9], "flat": int(p[10]), "seed": int(p[11]),
                          "w": w, "h": h})
    return cases


def run_case(case, cals, tex, out, logf, sets):
    d = os.path.join(out, case["id"])
    sc = os.path.join(d, "scene")
    os.makedirs(sc, exist_ok=True)
    el = ELEMENTS[case["element"]]
    cal = cals[(case["element"], case["cal_step"])]
    zn, zf = el["scene"]
    cw, ch = case.get("w", W), case.get("h", H)
    tpath = make_texture(case["texture"], tex[case["texture"]], d, cw, ch)
    cmd = [SIM, "scene", "--out", sc, "--cgh", cal["cgh"], "--texture", tpath,
           "--photons", str(case["photons"]), "--read-noise", str(case["read"]),
           "--bits", str(case["bits"]), "--seed", str(case["seed"])]
    cmd += shape_args(case["shape"], case["seed"], zn, zf, d, cw, ch)
    if case["flat"]:
        cmd += ["--flat", str(case["flat"]), "--flat-size", "0.35"]
    if case["colour"] == "rgb":
        cmd += ["--rgb"]
    elif case["colour"] == "bayer":
        cmd += ["--bayer", "RGGB"]
    if not os.path.exists(os.path.join(sc, "truth_depth.pfm")):
        run(cmd, logf)
    res = {}
    # what scripts/agree.sh runs through both builds: input, table, options
    with open(os.path.join(out, "agree.txt"), "a") as f:
        f.write("%s %s %s %s\n" % (case["id"], os.path.join(sc, "coded.ppm" if case["colour"] == "rgb" else "coded.pgm"),
                                   cal["grey"] if case["colour"] == "grey" else cal["rgb"],
                                   "--bayer RGGB" if case["colour"] == "bayer" else ""))
    for s in sets:
        calf = cal["grey"] if case["colour"] == "grey" else (cal["green"] if s.startswith("paper") else cal["rgb"])
        inp = os.path.join(sc, "coded.ppm" if case["colour"] == "rgb" else "coded.pgm")
        ext = "pgm" if case["colour"] == "grey" else "ppm"
        c = [DHPSF, "--calib", calf, "--in", inp] + OPTIONS[s] + \
            ["--depth", os.path.join(d, s + ".depth.pfm"), "--restored", os.path.join(d, s + ".restored." + ext),
             "--tiles", os.path.join(d, s + ".tiles.csv"), "--sigma", os.path.join(d, s + ".sigma.pfm")]
        if case["colour"] == "bayer":
            c += ["--bayer", "RGGB"]
        run(c, logf)
        step = int(OPTIONS[s][OPTIONS[s].index("--tile") + 1]) // 4
        if s.startswith("paper"):
            paper_border(d, s, step * 4, step)
        res[s] = score(sc, d, s, case, step)
    res["oracle256"] = score_oracle(sc)
    return res


def paper_border(d, set_name, m, step):
    """The paper's method has depth tiles only inside the frame: its depth map
    is rebuilt from the inner tiles of the run's tile grid (their median is
    over inner tiles only, as it always was), bilinear between their centres,
    held beyond the outermost ones, a pixel valid with half its weight from
    valid tiles — the core's interpolation before it had border tiles."""
    zp = os.path.join(d, set_name + ".depth.pfm")
    z0 = read_pfm(zp)
    h, w = z0.shape
    e = -(-(m // 4) // step)
    kr, kc = (h - m) // step + 1, (w - m) // step + 1
    zt = np.zeros((kr, kc)); vt = np.zeros((kr, kc))
    with open(os.path.join(d, set_name + ".tiles.csv")) as f:
        next(f)
        for line in f:
            row, col, th, p, conf, z, valid = line.strip().split(",")[:7]
            r, c = int(row) - e, int(col) - e
            if 0 <= r < kr and 0 <= c < kc and int(valid):
                zt[r, c], vt[r, c] = float(z), 1.0
    yp = np.clip((np.arange(h) - m / 2) / step, 0, kr - 1)
    xp = np.clip((np.arange(w) - m / 2) / step, 0, kc - 1)
    y0 = np.floor(yp).astype(int); x0 = np.floor(xp).astype(int)
    y1 = np.minimum(y0 + 1, kr - 1); x1 = np.minimum(x0 + 1, kc - 1)
    fy, fx = (yp - y0)[:, None], (xp - x0)[None, :]
    zs = np.zeros((h, w)); ws = np.zeros((h, w))
    for yy, xx, wt in ((y0, x0, (1 - fy) * (1 - fx)), (y0, x1, (1 - fy) * fx),
                       (y1, x0, fy * (1 - fx)), (y1, x1, fy * fx)):
        v = vt[yy][:, xx]
        zs += wt * v * zt[yy][:, xx]
        ws += wt * v
    z = np.where(ws >= 0.5, zs / np.maximum(ws, 1e-12), np.nan)
    write_pfm(zp, z)


def pct(v):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else "%.1f" % (100 * v)


def num(v, dec=2):
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else "%.*f" % (dec, v)


def table(cases, results, sets):
    print("| case | texture | shape | el | cal | photons/read/bits | colour | method | coverage % | "
          "within 1 / 2 / 5 mm % | oracle ±2 mm % | of oracle % | precision ±2 mm % | RMSE mm | flat rejected % | "
          "PSNR coded → restored dB | gain dB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c in cases:
        o = results[c["id"]].get("oracle256", {}).get("within2")
        for s in sets:
            r = results[c["id"]][s]
            print("| %s | %s | %s | %s | %d mm | %d/%g/%d | %s | %s | %s | %s / %s / %s | %s | %s | %s | %s | %s | %s → %s | %s |" % (
                c["id"], c["texture"], c["shape"], c["element"], c["cal_step"], c["photons"], c["read"],
                c["bits"], c["colour"], s, pct(r["coverage"]), pct(r["within1"]), pct(r["within2"]),
                pct(r["within5"]), pct(o), pct(r["within2"] / o) if o else "-", pct(r["precision2"]),
                num(r["rmse"]), pct(r["flat_reject"]),
                num(r["psnr_coded"]), num(r["psnr_restored"]), num(r["gain"])))


def pooled(cases, results, s):
    tp = sum(results[c["id"]][s]["textured_px"] for c in cases)
    cov = sum(results[c["id"]][s]["coverage"] * results[c["id"]][s]["textured_px"] for c in cases) / tp
    w2 = sum(results[c["id"]][s]["within2"] * results[c["id"]][s]["textured_px"] for c in cases) / tp
    fp = sum(results[c["id"]][s]["flat_px"] for c in cases)
    fr = (sum(results[c["id"]][s]["flat_reject"] * results[c["id"]][s]["flat_px"] for c in cases
              if results[c["id"]][s]["flat_px"]) / fp) if fp else float("nan")
    gains = [results[c["id"]][s]["gain"] for c in cases]
    return {"coverage": cov, "within2": w2, "precision2": w2 / cov if cov > 0 else float("nan"),
            "flat_reject": fr, "gain_mean": float(np.mean(gains)), "gain_min": float(np.min(gains))}


def summary(cases, results, label):
    print("\n**%s (%d cases), pooled over pixels:**\n" % (label, len(cases)))
    tp = sum(results[c["id"]]["oracle256"]["textured_px"] for c in cases)
    ow = sum(results[c["id"]]["oracle256"]["within2"] * results[c["id"]]["oracle256"]["textured_px"]
             for c in cases) / max(1, tp)
    print("| method | coverage % | within ±2 mm % of textured | of the oracle % | precision ±2 mm % | "
          "flat rejected % | gain mean / min dB |")
    print("|---|---|---|---|---|---|---|")
    print("| oracle256 (dominant surface) | 100.0 | %s | 100.0 | %s | - | - |" % (pct(ow), pct(ow)))
    for s in ("ours256", "paper256", "ours128", "ungated256"):
        if s not in results[cases[0]["id"]]:
            continue
        p = pooled(cases, results, s)
        print("| %s | %s | %s | %s | %s | %s | %s / %s |" % (s, pct(p["coverage"]), pct(p["within2"]),
              pct(p["within2"] / ow) if ow else "-", pct(p["precision2"]), pct(p["flat_reject"]),
              num(p["gain_mean"]), num(p["gain_min"])))
    if "paper256" not in results[cases[0]["id"]]:
        return
    o = pooled(cases, results, "ours256")
    low = [c["id"] for c in cases if results[c["id"]]["oracle256"]["within2"] >= 0.5 and
           results[c["id"]]["ours256"]["within2"] < 0.8 * results[c["id"]]["oracle256"]["within2"]]
    checks = [
        ("within ±2 mm >= 90% of the dominant-surface oracle, pooled", o["within2"] >= 0.9 * ow,
         "%s of %s (%s%%)" % (pct(o["within2"]), pct(ow), pct(o["within2"] / ow) if ow else "-")),
        ("within ±2 mm >= 80% of the oracle on every case whose oracle >= 50%", not low,
         "below on " + (",".join(low) if low else "none")),
        ("precision >= 90% within ±2 mm (issue 18)", o["precision2"] >= 0.90, pct(o["precision2"])),
        ("coverage >= 90% of textured pixels", o["coverage"] >= 0.90, pct(o["coverage"])),
        ("precision >= 95% within ±2 mm", o["precision2"] >= 0.95, pct(o["precision2"])),
        ("flat pixels invalid >= 95%", not (o["flat_reject"] < 0.95), pct(o["flat_reject"])),
        ("restored above coded on every case", o["gain_min"] > 0, "min %s dB" % num(o["gain_min"])),
        ("mean gain >= +3 dB", o["gain_mean"] >= 3, num(o["gain_mean"]) + " dB"),
    ]
    worse_f = [c["id"] for c in cases if results[c["id"]]["ours256"]["psnr_restored"] <
               results[c["id"]]["paper256"]["psnr_restored"]]
    checks.append(("restored >= the paper's filter on every case", not worse_f,
                   "below on " + (",".join(worse_f) if worse_f else "none")))
    worse_d = [c["id"] for c in cases if results[c["id"]]["ours256"]["within2"] <
               results[c["id"]]["paper256"]["within2"]]
    checks.append(("within ±2 mm never below the paper's", not worse_d,
                   "below on " + (",".join(worse_d) if worse_d else "none")))
    print("\n| target (M = 256, defaults) | measured | met |")
    print("|---|---|---|")
    for name, ok, v in checks:
        print("| %s | %s | %s |" % (name, v, "yes" if ok else "**no**"))


def sigma_table(cases, results, s="ours256"):
    """σ coverage per case and pooled: issue 18's target is 90–98 % of the
    valid pixels within ±2σ on every case, median σ <= 2 mm where the
    oracle is >= 90 %."""
    if s not in results[cases[0]["id"]] or "sigma_cov2" not in results[cases[0]["id"]][s]:
        return
    print("\n**Error bars (%s): share of valid textured pixels within ±2σ of the truth, median σ:**\n" % s)
    print("| case | valid px | within ±2σ % | median σ mm | oracle ±2 mm % |")
    print("|---|---|---|---|---|")
    n_all = cov_all = 0
    bad = []
    for c in cases:
        r = results[c["id"]][s]
        o = results[c["id"]].get("oracle256", {}).get("within2")
        print("| %s | %d | %s | %s | %s |" % (c["id"], r["sigma_px"], pct(r["sigma_cov2"]), num(r["sigma_med"]), pct(o)))
        if r["sigma_px"]:
            n_all += r["sigma_px"]
            cov_all += r["sigma_cov2"] * r["sigma_px"]
            if not (0.90 <= r["sigma_cov2"] <= 0.98) or (o is not None and o >= 0.9 and r["sigma_med"] > 2):
                bad.append(c["id"])
    print("| pooled | %d | %s | - | - |" % (n_all, pct(cov_all / n_all) if n_all else "-"))
    print("\nσ target (90–98 %% within ±2σ on every case, median σ <= 2 mm where the oracle >= 90 %%): %s" %
          ("met" if not bad else "**not met** on " + ",".join(bad)))
    print("\n**Calibration curve (%s, pooled): true |error| against σ**\n" % s)
    print("| σ bin mm | pixels | median σ mm | within ±2σ % | RMS error mm | median error mm |")
    print("|---|---|---|---|---|---|")
    nb = len(SIGMA_EDGES) - 1
    for k in range(nb):
        rows = [results[c["id"]][s]["sigma_bins"][k] for c in cases if results[c["id"]][s].get("sigma_bins")]
        n = sum(b[2] for b in rows)
        if not n:
            continue
        cov = sum(b[3] * b[2] for b in rows if b[2]) / n
        rms = math.sqrt(sum(b[4] ** 2 * b[2] for b in rows if b[2]) / n)
        med_e = sum(b[5] * b[2] for b in rows if b[2]) / n   # pixel-weighted mean of the cases' medians
        med_s = sum(b[6] * b[2] for b in rows if b[2]) / n
        a, b_ = SIGMA_EDGES[k], SIGMA_EDGES[k + 1]
        print("| %g..%s | %d | %s | %s | %s | %s |" % (a, "inf" if b_ > 1e8 else "%g" % b_, n, num(med_s), pct(cov),
              num(rms), num(med_e)))


def confidence_curve(cases, results, s="ours256"):
    if s not in results[cases[0]["id"]]:
        return
    """Share of tiles off by > 2 mm per confidence bin (tiles whose window
    crosses no depth jump): what the confidence means."""
    rows = []
    for c in cases:
        for conf, err, valid, jump in results[c["id"]][s]["tiles"]:
            if not jump:
                rows.append((conf, err))
    if not rows:
        return
    edges = [-1e9, 0, 1, 2, 3, 4, 5, 6, 8, 10, 1e9]
    print("\n**Confidence against error (%s, dev cases, tiles whose window crosses no depth jump; "
          "error of the tile's depth after the 3x3 median against the Hann-weighted truth):**\n" % s)
    print("| conf | tiles | with a peak in range % | off by > 2 mm % (of those) |")
    print("|---|---|---|---|")
    for a, b in zip(edges[:-1], edges[1:]):
        sel = [e for cf, e in rows if a <= cf < b]
        if not sel:
            continue
        fin = [e for e in sel if math.isfinite(e)]
        bad = sum(1 for e in fin if e > 2.0)
        print("| %s..%s | %d | %s | %s |" % ("-inf" if a < -1e8 else "%g" % a, "inf" if b > 1e8 else "%g" % b, len(sel),
              pct(len(fin) / len(sel)), pct(bad / len(fin)) if fin else "-"))


def main():
    args = sys.argv[1:]
    out = "out/eval"
    only = None
    report = False
    sets = ["ours256", "paper256", "ours128"]
    case_file = CASES
    i = 0
    while i < len(args):
        if args[i] == "--out":
            out = args[i + 1]; i += 1
        elif args[i] == "--cases":
            only = set(args[i + 1].split(",")); i += 1
        elif args[i] == "--sets":
            sets = args[i + 1].split(","); i += 1
        elif args[i] == "--case-file":
            case_file = args[i + 1]; i += 1
        elif args[i] == "--report":
            report = True
        else:
            sys.exit("usage: eval/run.py [--cases ID,...] [--sets SET,...] [--out DIR] [--case-file FILE] [--report]\n"
                     "  --report: no runs, the tables again from DIR/results.json (the oracle added if missing)")
        i += 1
    for t in (SIM, CALIB, DHPSF):
        if not os.access(t, os.X_OK):
            sys.exit("eval: missing %s (build with: make B=%s tools)" % (t, B))
    if report:
        with open(os.path.join(out, "results.json")) as f:
            j = json.load(f)
        cases = [c for c in j["cases"] if only is None or c["id"] in only]
        results = j["results"]
        sets = [s for s in results[cases[0]["id"]] if s != "oracle256"]
        for c in cases:
            if "oracle256" not in results[c["id"]]:
                results[c["id"]]["oracle256"] = score_oracle(os.path.join(out, c["id"], "scene"))
        with open(os.path.join(out, "results.json"), "w") as f:
            json.dump({"cases": j["cases"], "results": results, "case_file": j.get("case_file", CASES)}, f)
        print_report(cases, results, sets, {}, time.time(), j.get("case_file", CASES))
        return
    os.makedirs(out, exist_ok=True)
    logf = os.path.join(out, "log")
    open(logf, "w").close()
    open(os.path.join(out, "agree.txt"), "w").close()
    t0 = time.time()
    cases = [c for c in read_cases(case_file) if only is None or c["id"] in only]
    tex = textures()
    need = sorted({(c["element"], c["cal_step"]) for c in cases})
    cals = calibrations(out, sorted({e for e, _ in need}), sorted({s for _, s in need}), logf)
    results = {}
    for c in cases:
        log("eval: %s (%s) %s %s el %s" % (c["id"], c["split"], c["texture"], c["shape"], c["element"]))
        results[c["id"]] = run_case(c, cals, tex, out, logf, sets)
    with open(os.path.join(out, "results.json"), "w") as f:
        json.dump({"cases": cases, "results": results, "case_file": case_file}, f)
    print_report(cases, results, sets, cals, t0, case_file)


def print_report(cases, results, sets, cals, t0, case_file=CASES):
    held = [c for c in cases if c["split"] == "held"]
    dev = [c for c in cases if c["split"] == "dev"]
    sizes = sorted({"%dx%d" % (c.get("w", W), c.get("h", H)) for c in cases})
    print("## Held-out third, %s (never used to choose a default)\n" % ", ".join(sizes))
    if held:
        table(held, results, sets)
        summary(held, results, "Held-out")
        sigma_table(held, results)
    print("\n## Development cases, %s\n" % ", ".join(sizes))
    if dev:
        table(dev, results, sets)
        summary(dev, results, "Development")
        sigma_table(dev, results)
        confidence_curve(dev, results, "ungated256" if "ungated256" in sets else "ours256")
    print("\nScenes %s px; textures eval/textures.txt; cases %s; elements:" % (", ".join(sizes), case_file))
    for k, e in ELEMENTS.items():
        print("  %s: %s; calibrated %d..%d mm, scene depths %d..%d mm" % (k, e["what"], e["cal"][0], e["cal"][1],
              e["scene"][0], e["scene"][1]))
    for k, v in sorted(cals.items()):
        if v["note"]:
            print("NOTE: element %s, %d mm: per-channel calibration refused, colour uses green's table: %s" %
                  (k[0], k[1], v["note"]))
    print("Methods: ours256 = dhpsf defaults at M=256 q=4; paper256 = CoG, sigma-hat 18, SNR 33, no gate "
          "(green's table for colour); ours128 = defaults at M=128. %d s." % (time.time() - t0))


if __name__ == "__main__":
    main()
