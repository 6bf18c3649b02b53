"""Every error path of the module: an exception of the documented type, never a crash."""
import glob
import os
import re
import subprocess

import numpy as np
import pytest

from conftest import DATA, read_pnm, tool


@pytest.fixture(scope="module")
def cal(dhpsf_mod, scene):
    return dhpsf_mod.Calibration(scene["cal"])


@pytest.fixture(scope="module")
def frame(scene):
    return read_pnm(scene["grey8"])


@pytest.fixture(scope="module")
def proc(dhpsf_mod, cal):
    return dhpsf_mod.Processor(cal, 320, 256)


# ------------------------------------------------------------ calibration


def cli_calib_error(path, frame_path):
    """The CLI's one line for a calibration that does not load, without 'dhpsf: '."""
    p = subprocess.run([tool("dhpsf"), "--calib", path, "--in", frame_path], stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    assert p.returncode == 1
    return p.stderr.strip().split("dhpsf: ", 1)[1]


BAD = sorted(glob.glob(os.path.join(DATA, "bad_*.cal")))


@pytest.mark.parametrize("path", BAD, ids=[os.path.basename(p) for p in BAD])
def test_bad_calibration_names_file_and_line(dhpsf_mod, scene, path):
    with pytest.raises(dhpsf_mod.CalibrationError) as ei:
        dhpsf_mod.Calibration(path)
    e = ei.value
    assert isinstance(e, ValueError)
    assert e.filename == path and e.code < 0
    # the same file:line and reason as the command line, the member rejected after it (when known)
    msg = cli_calib_error(path, scene["grey8"])
    assert str(e).startswith(msg), (str(e), msg)
    m = re.match(re.escape(path) + r":(\d+): ", msg)
    assert e.lineno == (int(m.group(1)) if m else None)
    # from_bytes: the same error under the name given
    with open(path, "rb") as f:
        data = f.read()
    with pytest.raises(dhpsf_mod.CalibrationError) as ei2:
        dhpsf_mod.Calibration.from_bytes(data, name="x.cal")
    assert ei2.value.lineno == e.lineno and ei2.value.code == e.code and ei2.value.filename == "x.cal"
    assert str(ei2.value).startswith("x.cal")


def test_calibration_files(dhpsf_mod, tmp_path):
    missing = str(tmp_path / "nope.cal")
    with pytest.raises(FileNotFoundError) as ei:
        dhpsf_mod.Calibration(missing)
    assert ei.value.filename == missing
    with pytest.raises(IsADirectoryError):
        dhpsf_mod.Calibration(str(tmp_path))
    empty = tmp_path / "empty.cal"
    empty.write_bytes(b"")
    with pytest.raises(dhpsf_mod.CalibrationError):
        dhpsf_mod.Calibration(empty)  # a PathLike
    big = tmp_path / "big.cal"
    big.write_bytes(b"#" * ((4 << 20) + 1))
    with pytest.raises(dhpsf_mod.CalibrationError, match="larger than"):
        dhpsf_mod.Calibration(big)
    with pytest.raises(TypeError):
        dhpsf_mod.Calibration(42)
    with pytest.raises(TypeError):
        dhpsf_mod.Calibration()
    with pytest.raises(TypeError):
        dhpsf_mod.Calibration.from_bytes("text, not bytes")
    with pytest.raises(dhpsf_mod.CalibrationError):
        dhpsf_mod.Calibration.from_bytes(b"")
    with pytest.raises(dhpsf_mod.CalibrationError):
        dhpsf_mod.Calibration.from_bytes(b"\0" * 100)


def test_calibration_attributes_and_blob(dhpsf_mod, scene, tmp_path):
    cal = dhpsf_mod.Calibration(scene["cal"])
    text = open(scene["cal"]).read()
    rows = [l.split() for l in text.splitlines() if re.match(r"^\d", l)]
    assert cal.n_samples == len(rows) == cal.z_mm.size
    assert cal.z_range == (float(np.float32(rows[0][0])), float(np.float32(rows[-1][0])))
    assert cal.channels == 1 and cal.name == scene["cal"]
    lo, hi = cal.theta_range
    assert lo < hi and cal.p_range[0] <= cal.p_range[1] and cal.sigma_px > 0
    assert not cal.z_mm.flags.writeable
    assert abs(cal.z(float(cal.theta_deg[3]) % 180) - float(cal.z_mm[3])) < 1e-3
    assert np.isnan(cal.z(179.9)) or cal.theta_range[1] > 179.9
    # the blob form (dhpsf-caltool), from a file and from bytes, is the same table
    blob = tmp_path / "cal.bin"
    subprocess.run([tool("dhpsf-caltool"), "convert", scene["cal"], str(blob)], check=True,
                   stdout=subprocess.DEVNULL)
    data = blob.read_bytes()
    assert data[:4] == b"DHPC"
    for c2 in (dhpsf_mod.Calibration(blob), dhpsf_mod.Calibration.from_bytes(data),
               dhpsf_mod.Calibration.from_bytes(cal.to_text().encode())):
        assert np.array_equal(c2.z_mm, cal.z_mm) and np.array_equal(c2.theta_deg, cal.theta_deg)
        assert np.array_equal(c2.p_px, cal.p_px) and c2.suggested == cal.suggested
    bad = bytearray(data)
    bad[40] ^= 1
    with pytest.raises(dhpsf_mod.CalibrationError, match="checksum|CRC|crc"):
        dhpsf_mod.Calibration.from_bytes(bytes(bad))
    with pytest.raises(dhpsf_mod.CalibrationError, match="truncated"):
        dhpsf_mod.Calibration.from_bytes(data[:-8])
    rgb = dhpsf_mod.Calibration(os.path.join(DATA, "good_rgb.cal"))
    assert rgb.channels == 3


# ------------------------------------------------------------ processor


def test_processor_arguments(dhpsf_mod, cal):
    P = dhpsf_mod.Processor
    type_errors = [
        lambda: P(),
        lambda: P(cal),
        lambda: P(cal, 320),
        lambda: P("cal.txt", 320, 256),
        lambda: P(cal, 320.0, 256),
        lambda: P(cal, "320", 256),
        lambda: P(cal, 320, 256, 1, 2),
        lambda: P(cal, 320, 256, width=320),
        lambda: P(cal, 320, 256, channels="3"),
        lambda: P(cal, 320, 256, tile="64"),
        lambda: P(cal, 320, 256, tile=64.0),
        lambda: P(cal, 320, 256, q=True),
        lambda: P(cal, 320, 256, smooth="1"),
        lambda: P(cal, 320, 256, annulus=5),
        lambda: P(cal, 320, 256, annulus=(5,)),
        lambda: P(cal, 320, 256, annulus=("a", "b")),
        lambda: P(cal, 320, 256, peak=1),
        lambda: P(cal, 320, 256, bayer=1),
        lambda: P(cal, 320, 256, tile=64, tile_w=64),
        lambda: P(cal, 320, 256, smooth=1, smooth_px=1),
        lambda: P(cal, 320, 256, snr=10, wiener_snr=10),
        lambda: P(cal, 320, 256, threads=1, workers=1),
        lambda: P(cal, 320, 256, annulus=(5, 9), annulus_lo_px=5),
        lambda: P(cal, 320, 256, no_such_option=1),
        lambda: P(cal, 320, 256, channels=1, planes=1),
    ]
    for i, f in enumerate(type_errors):
        with pytest.raises(TypeError):
            f()
            pytest.fail("case %d raised nothing" % i)
    value_errors = [
        (lambda: P(cal, 0, 256), "width"),
        (lambda: P(cal, 320, -1), "height"),
        (lambda: P(cal, 320, 256, channels=2), "channels"),
        (lambda: P(cal, 320, 256, tile=48), "power of two"),
        (lambda: P(cal, 320, 256, tile=2048), "tile"),
        (lambda: P(cal, 320, 256, tile_w=100), "tile_w"),
        (lambda: P(cal, 320, 256, q=9), "q="),
        (lambda: P(cal, 320, 256, q=0), "q="),
        (lambda: P(cal, 320, 256, q=1), "q"),  # restoration needs overlapping windows
        (lambda: P(cal, 320, 256, restore_q=3), "restore_q"),
        (lambda: P(cal, 320, 256, median=4), "median"),
        (lambda: P(cal, 320, 256, smooth=0), "smooth"),
        (lambda: P(cal, 320, 256, smooth=float("nan")), "smooth"),
        (lambda: P(cal, 320, 256, snr=-1.0), "snr"),
        (lambda: P(cal, 320, 256, conf_min=0), "conf_min"),
        (lambda: P(cal, 320, 256, wiener_sigma=1e9), "wiener_sigma"),
        (lambda: P(cal, 320, 256, annulus=(9, 5)), "annulus"),
        (lambda: P(cal, 320, 256, annulus_lo_px=5.0), "annulus"),
        (lambda: P(cal, 320, 256, annulus=(5, 60)), "annulus"),  # does not fit the tile
        (lambda: P(cal, 320, 256, peak="gauss"), "peak"),
        (lambda: P(cal, 320, 256, bayer="RGBG"), "bayer"),
        (lambda: P(cal, 320, 256, threads=0), "threads"),
        (lambda: P(cal, 320, 256, threads=65), "threads"),
        (lambda: P(cal, 100, 256), "smaller than the 128x128 tile"),
        (lambda: P(cal, 320, 100), "smaller than the 128x128 tile"),
        (lambda: P(cal, 320, 256, tile=512), "smaller than"),
    ]
    for f, what in value_errors:
        with pytest.raises(ValueError, match=re.escape(what)):
            f()


def test_process_errors(dhpsf_mod, proc, frame):
    type_errors = [
        frame.astype(np.int32),
        frame.astype(np.float64),
        frame.astype(bool),
        frame.astype(np.int16),
        frame.astype(">u2") if np.little_endian else frame.astype("<u2"),
        frame.astype(np.complex64),
        [[1, 2], [3, 4]],
        None,
        "a frame",
    ]
    for v in type_errors:
        with pytest.raises(TypeError):
            proc.process(v)
    with pytest.raises(TypeError):
        proc.process()
    with pytest.raises(TypeError):
        proc.process(frame, frame)
    rgb = np.stack([frame] * 3, axis=2)
    value_errors = [
        (frame.ravel(), "1-dimensional"),
        (frame[None], "channel"),
        (frame[:, :, None, None], "4-dimensional"),
        (rgb, "3 channels"),
        (np.stack([frame] * 2, axis=2), "channel"),
        (frame[:200], "made for 320x256"),
        (np.zeros((64, 64), np.uint8), "smaller than the 128x128 tile"),
        (frame[::-1], "strides"),
        (frame[:, ::-1], "strides"),
        (np.asfortranarray(frame), "strides"),
        (np.broadcast_to(frame[:1], frame.shape), "strides"),
        (np.zeros((256, 320, 0), np.uint8), "channel"),
    ]
    for v, what in value_errors:
        with pytest.raises(ValueError, match=re.escape(what)):
            proc.process(v)
    # a misaligned uint16 frame
    buf = np.zeros(256 * 320 * 2 + 1, np.uint8)
    odd = buf[1:].view(np.uint16).reshape(256, 320)
    assert not odd.flags.aligned
    with pytest.raises(ValueError, match="strides"):
        proc.process(odd)
    # non-finite samples are refused, and the processor still works afterwards
    for bad in (np.nan, np.inf, -np.inf):
        f = frame.astype(np.float32)
        f[100, 100] = bad
        with pytest.raises(ValueError, match="NaN or infinite"):
            proc.process(f)
    r = proc.process(frame)
    assert np.isfinite(r.depth).any()


def test_bayer_errors(dhpsf_mod, cal, frame):
    p = dhpsf_mod.Processor(cal, 320, 256, bayer="RGGB")
    assert p.channels == 3 and p.bayer == "RGGB"
    with pytest.raises(TypeError, match="Bayer"):
        p.process(frame.astype(np.float32))
    with pytest.raises(ValueError, match="Bayer"):
        p.process(np.stack([frame] * 3, axis=2))
    with pytest.raises(ValueError, match="strides"):
        p.process(np.zeros((256, 640), np.uint8)[:, ::2])
    # green only: one plane
    g = dhpsf_mod.Processor(cal, 320, 256, bayer="GRBG", channels=1)
    assert g.process(frame).restored.shape == (256, 320)


def test_one_call_errors(dhpsf_mod, scene, frame, tmp_path):
    with pytest.raises(TypeError):
        dhpsf_mod.process(frame)
    with pytest.raises(TypeError, match="calibration"):
        dhpsf_mod.process(frame, 42)
    with pytest.raises(FileNotFoundError):
        dhpsf_mod.process(frame, str(tmp_path / "none.cal"))
    with pytest.raises(ValueError, match="smaller than"):
        dhpsf_mod.process(np.zeros((100, 320), np.uint8), scene["cal"])
    with pytest.raises(ValueError):
        dhpsf_mod.process(frame.ravel(), scene["cal"])
    with pytest.raises(TypeError):
        dhpsf_mod.process(frame, scene["cal"], bogus=1)
    r = dhpsf_mod.process(frame, scene["cal"], depth_only=True)
    assert r.restored is None and r.sigma.shape == frame.shape
    assert r.tiles.dtype.names == ("theta", "p", "confidence", "z", "valid", "sigma")
    assert r.tiles.dtype == dhpsf_mod.tile_dtype
