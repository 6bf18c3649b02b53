"""What the Python module's tests share: the build, a simulated scene, the CLI.

tests/python/test_python.sh sets DHPSF_BUILD (the build directory, absolute)
and PYTHONPATH=$DHPSF_BUILD/python. The scene is made once per session the
way tests/support/shelltest.sh does it: a point-source stack from the
simulator's fast two-lobe PSF, calibrated by dhpsf-calib, and a coded scene.
"""
import os
import subprocess

import numpy as np
import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.environ.get("DHPSF_BUILD", os.path.join(ROOT, "build"))
DATA = os.path.join(ROOT, "tests", "data")


def tool(name):
    path = os.path.join(BUILD, name)
    if not os.access(path, os.X_OK):
        pytest.fail("%s is not built (make tools)" % path)
    return path


def run(args, **kw):
    """Runs a program; fails the test with its stderr when it fails."""
    p = subprocess.run(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)
    if p.returncode != 0:
        pytest.fail("%s: exit %d\n%s%s" % (" ".join(args), p.returncode, p.stdout, p.stderr))
    return p


def cli(*args):
    return run([tool("dhpsf")] + [str(a) for a in args])


# ------------------------------------------------------------------ files


def read_pnm(path):
    """P5/P6, 8 or 16 bit (big-endian, as Netpbm defines it): an array of the file's values."""
    with open(path, "rb") as f:
        data = f.read()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos)
            continue
        end = pos
        while not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    pos += 1
    magic, w, h, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    ch = 3 if magic == b"P6" else 1
    dt = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
    a = np.frombuffer(data, dtype=dt, count=w * h * ch, offset=pos)
    a = a.astype(np.uint8 if maxval < 256 else np.uint16)
    return a.reshape((h, w, 3) if ch == 3 else (h, w))


def write_pnm(path, a):
    maxval = 255 if a.dtype == np.uint8 else 65535
    h, w = a.shape[:2]
    with open(path, "wb") as f:
        f.write(b"P%d\n%d %d\n%d\n" % (6 if a.ndim == 3 else 5, w, h, maxval))
        f.write(a.astype(np.uint8 if maxval == 255 else ">u2").tobytes())


def read_pfm(path):
    """PFM (Pf/PF, negative scale = little-endian), rows top first as the tools mean them."""
    with open(path, "rb") as f:
        magic = f.readline().strip()
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        a = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    ch = 3 if magic == b"PF" else 1
    a = a.reshape((h, w, 3) if ch == 3 else (h, w))[::-1]
    return np.ascontiguousarray(a, dtype=np.float32)


def read_tiles_csv(path):
    """dhpsf --tiles: row,col,theta_deg,p_px,conf,z_mm,valid, 9 significant digits (exact for float32)."""
    rows = np.genfromtxt(path, delimiter=",", names=True, dtype=None, encoding="ascii")
    return rows


def bits(a):
    """The float32 bit patterns, to compare bit for bit (NaNs included)."""
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


# ------------------------------------------------------------------ scene


@pytest.fixture(scope="session")
def scene(tmp_path_factory):
    """dict: cal (path), grey8, grey16 (PGM paths) of one simulated 320x256 scene, and dir."""
    d = tmp_path_factory.mktemp("scene")
    sim = tool("dhpsf-sim")
    psf = ["--psf", "twolobe"]
    run([sim, "stack", "--out", str(d / "stack")] + psf)
    run([tool("dhpsf-calib"), "--stack", str(d / "stack" / "stack.csv"), "--out", str(d / "cal.txt")])
    run([sim, "scene", "--out", str(d / "s8"), "--size", "320x256"] + psf)
    run([sim, "scene", "--out", str(d / "s16"), "--size", "320x256", "--bits", "16", "--seed", "2"] + psf)
    return {
        "dir": d,
        "cal": str(d / "cal.txt"),
        "grey8": str(d / "s8" / "coded.pgm"),
        "grey16": str(d / "s16" / "coded.pgm"),
    }


@pytest.fixture(scope="session")
def dhpsf_mod():
    import dhpsf

    if dhpsf.arithmetic != "float":
        pytest.skip("the module is built on the fixed-point core")
    return dhpsf
