"""The module's results against the dhpsf command line on simulated frames.

Depth, confidence, σ and the restored image through the CLI's float32 PFM
outputs and the tiles through its --tiles CSV (9 significant digits: exact
for float32) are compared bit for bit; the restored PGM within its format's
rounding (the CLI's own clamp and round to nearest, reproduced here).
"""
import numpy as np
import pytest

from conftest import bits, cli, read_pfm, read_pnm, read_tiles_csv, write_pnm


def cli_outputs(tmp_path, cal, image, *opts, restored_ext=".pfm"):
    """Runs dhpsf on image; returns depth, conf, restored (None with --depth-only), tiles, sigma."""
    d, c, r, t, s = (tmp_path / n for n in ("d.pfm", "c.pfm", "r" + restored_ext, "t.csv", "s.pfm"))
    args = ["--calib", cal, "--in", image, "--depth", d, "--conf", c, "--tiles", t, "--sigma", s] + list(opts)
    if "--depth-only" not in opts:
        args += ["--restored", r]
    cli(*args)
    restored = None
    if "--depth-only" not in opts:
        restored = read_pfm(r) if restored_ext == ".pfm" else read_pnm(r)
    return read_pfm(d), read_pfm(c), restored, read_tiles_csv(t), read_pfm(s)


def assert_same(res, ref, planes=1):
    depth, conf, restored, tiles, sigma = ref
    assert res.depth.dtype == np.float32 and res.depth.shape == depth.shape
    assert np.array_equal(bits(res.depth), bits(depth)), "depth differs from the CLI's"
    assert np.array_equal(bits(res.confidence), bits(conf)), "confidence differs from the CLI's"
    if restored is None:
        assert res.restored is None
    else:
        assert res.restored.shape == restored.shape
        assert np.array_equal(bits(res.restored), bits(restored)), "restored differs from the CLI's"
    t = res.tiles.reshape(-1)
    assert t.size == tiles.size
    assert np.array_equal(bits(t["theta"]), bits(tiles["theta_deg"]))
    assert np.array_equal(bits(t["p"]), bits(tiles["p_px"]))
    assert np.array_equal(bits(t["confidence"]), bits(tiles["conf"]))
    assert np.array_equal(bits(t["z"]), bits(tiles["z_mm"]))
    assert np.array_equal(t["valid"], tiles["valid"].astype(bool))
    assert np.array_equal(bits(t["sigma"]), bits(tiles["sigma_mm"]))
    assert res.sigma.dtype == np.float32 and res.sigma.shape == depth.shape
    assert np.array_equal(bits(res.sigma), bits(sigma)), "sigma differs from the CLI's"
    # σ is there exactly where depth is, and positive
    assert np.array_equal(np.isfinite(res.sigma), np.isfinite(res.depth))
    assert (res.sigma[np.isfinite(res.sigma)] > 0).all()
    # the frame had depth: not a vacuous comparison
    assert np.isfinite(res.depth).mean() > 0.3


def test_grey8_matches_cli(dhpsf_mod, scene, tmp_path):
    frame = read_pnm(scene["grey8"])
    assert frame.dtype == np.uint8
    cal = dhpsf_mod.Calibration(scene["cal"])
    proc = dhpsf_mod.Processor(cal, frame.shape[1], frame.shape[0])
    assert_same(proc.process(frame), cli_outputs(tmp_path, scene["cal"], scene["grey8"]))


def test_grey16_matches_cli(dhpsf_mod, scene, tmp_path):
    frame = read_pnm(scene["grey16"])
    assert frame.dtype == np.uint16
    res = dhpsf_mod.process(frame, scene["cal"])
    assert_same(res, cli_outputs(tmp_path, scene["cal"], scene["grey16"]))


def test_restored_pgm_within_rounding(dhpsf_mod, scene, tmp_path):
    """The CLI's PGM is the float restoration clamped to [0, maxval] and rounded to nearest."""
    frame = read_pnm(scene["grey8"])
    res = dhpsf_mod.process(frame, scene["cal"])
    _, _, pgm, _, _ = cli_outputs(tmp_path, scene["cal"], scene["grey8"], restored_ext=".pgm")
    r = res.restored
    expect = np.where(~(r > 0), 0, np.where(r >= 255, 255, np.rint(r))).astype(np.uint8)
    assert np.array_equal(pgm, expect)
    inside = (r > 0) & (r < 255)
    assert np.abs(pgm[inside].astype(np.float64) - r[inside]).max() <= 0.5


def test_rgb_matches_cli(dhpsf_mod, scene, tmp_path):
    grey = read_pnm(scene["grey8"])
    rgb = np.stack([np.roll(grey, 3, axis=1), grey, np.roll(grey, -2, axis=0)], axis=2)
    path = tmp_path / "rgb.ppm"
    write_pnm(path, rgb)
    proc = dhpsf_mod.Processor(dhpsf_mod.Calibration(scene["cal"]), 320, 256, channels=3)
    res = proc.process(rgb)
    assert res.restored.shape == (256, 320, 3)
    assert_same(res, cli_outputs(tmp_path, scene["cal"], str(path)), planes=3)


@pytest.mark.parametrize("pattern", ["RGGB", "GBRG"])
@pytest.mark.parametrize("key", ["grey8", "grey16"])
def test_bayer_matches_cli(dhpsf_mod, scene, tmp_path, pattern, key):
    mosaic = read_pnm(scene[key])
    res = dhpsf_mod.process(mosaic, scene["cal"], bayer=pattern)
    assert res.restored.shape == mosaic.shape + (3,)
    assert_same(res, cli_outputs(tmp_path, scene["cal"], scene[key], "--bayer", pattern), planes=3)


OPTION_SETS = [
    ({"tile": 64, "q": 2, "median": 5}, ["--tile", "64", "--q", "2", "--median", "5"]),
    ({"peak": "cog", "conf_min": 2.0, "snr": 100.0}, ["--peak", "cog", "--conf-min", "2", "--snr", "100"]),
    ({"annulus": (5.0, 9.0), "smooth": 1.25, "wiener_sigma": 12.0},
     ["--annulus", "5,9", "--smooth", "1.25", "--wiener-sigma", "12"]),
    ({"restore_q": 2, "threads": 1}, ["--restore-q", "2", "--threads", "1"]),
    ({"tile_w": 64, "tile_h": 128, "median": 1}, ["--tile-w", "64", "--tile-h", "128", "--median", "1"]),
    ({"depth_only": True, "threads": 2}, ["--depth-only", "--threads", "2"]),
    ({"max_sigma": 0.8, "conf_min": "none"}, ["--max-sigma", "0.8", "--conf-min", "none"]),
    ({"max_sigma": "none"}, ["--max-sigma", "none"]),
]


@pytest.mark.parametrize("opts,args", OPTION_SETS, ids=[str(o) for o, _ in OPTION_SETS])
def test_options_match_cli(dhpsf_mod, scene, tmp_path, opts, args):
    frame = read_pnm(scene["grey8"])
    res = dhpsf_mod.process(frame, dhpsf_mod.Calibration(scene["cal"]), **opts)
    assert_same(res, cli_outputs(tmp_path, scene["cal"], scene["grey8"], *args))


def test_config_field_names(dhpsf_mod, scene):
    """The dhpsf_config members' own names work as well as the CLI's."""
    frame = read_pnm(scene["grey8"])
    cal = dhpsf_mod.Calibration(scene["cal"])
    a = dhpsf_mod.process(frame, cal, smooth=1.25, snr=100.0, annulus=(5.0, 9.0), threads=1)
    b = dhpsf_mod.process(frame, cal, smooth_px=1.25, wiener_snr=100.0, annulus_lo_px=5.0, annulus_hi_px=9.0,
                          workers=1)
    assert np.array_equal(bits(a.depth), bits(b.depth))
    assert np.array_equal(bits(a.restored), bits(b.restored))


def test_defaults_are_the_calibrations(dhpsf_mod, scene):
    cal = dhpsf_mod.Calibration(scene["cal"])
    proc = dhpsf_mod.Processor(cal, 320, 256)
    cfg = proc.config
    sug = cal.suggested
    assert cfg["tile_w"] == cfg["tile_h"] == sug["tile"]
    assert cfg["q"] == sug["q"] and cfg["restore_q"] == cfg["q"]
    assert cfg["annulus"] == sug["annulus"] and cfg["smooth"] == sug["smooth"]
    assert cfg["median"] == (3 if sug["tile"] < 256 else 1)
    assert cfg["conf_min"] == 1.0 and cfg["tex_min"] == 1.0
    assert cfg["peak"] == "fit" and cfg["depth_only"] is False
    # "none", as the CLI's: no such test
    off = dhpsf_mod.Processor(cal, 320, 256, conf_min="none", tex_min="none").config
    assert off["conf_min"] < 0 and off["tex_min"] < 0
    assert cfg["channels"] == 1 and cfg["threads"] >= 1
    assert proc.grid == proc.process(np.zeros((256, 320), np.uint8) + 7).tiles.shape


def test_float32_and_layouts_agree(dhpsf_mod, scene):
    """float32 frames and every layout a band can describe give the contiguous uint8 result."""
    frame = read_pnm(scene["grey8"])
    proc = dhpsf_mod.Processor(dhpsf_mod.Calibration(scene["cal"]), 320, 256)
    ref = proc.process(frame)
    big = np.zeros((256, 400), np.uint8)
    big[:, 40:360] = frame
    strided = np.zeros((256, 640), np.uint8)
    strided[:, ::2] = frame
    variants = {
        "float32": frame.astype(np.float32),
        "row stride": big[:, 40:360],
        "pixel stride 2": strided[:, ::2],
        "H x W x 1": frame[:, :, None],
        "uint16": frame.astype(np.uint16),
        "memoryview": memoryview(frame),
    }
    for name, v in variants.items():
        r = proc.process(v)
        assert np.array_equal(bits(r.depth), bits(ref.depth)), name
        assert np.array_equal(bits(r.restored), bits(ref.restored)), name


def test_rgb_layouts_agree(dhpsf_mod, scene):
    grey = read_pnm(scene["grey8"])
    rgb = np.stack([np.roll(grey, 5, axis=1), grey, np.roll(grey, 4, axis=0)], axis=2)
    proc = dhpsf_mod.Processor(dhpsf_mod.Calibration(scene["cal"]), 320, 256, channels=3, threads=2)
    ref = proc.process(rgb)
    planar = np.ascontiguousarray(np.moveaxis(rgb, 2, 0))  # 3 x H x W in memory
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    for name, v in {"planar view": np.moveaxis(planar, 0, 2), "BGR reversed view": bgr[:, :, ::-1],
                    "float32": rgb.astype(np.float32)}.items():
        r = proc.process(v)
        assert np.array_equal(bits(r.depth), bits(ref.depth)), name
        assert np.array_equal(bits(r.restored), bits(ref.restored)), name


def test_threads_same_result(dhpsf_mod, scene):
    frame = read_pnm(scene["grey8"])
    cal = dhpsf_mod.Calibration(scene["cal"])
    one = dhpsf_mod.process(frame, cal, threads=1)
    for n in (2, 3, 4):
        r = dhpsf_mod.process(frame, cal, threads=n)
        assert np.array_equal(bits(r.depth), bits(one.depth)), n
        assert np.array_equal(bits(r.restored), bits(one.restored)), n


def test_max_sigma_limits_sigma(dhpsf_mod, scene):
    """max_sigma invalidates the pixels above it, and only makes fewer valid."""
    frame = read_pnm(scene["grey8"])
    cal = dhpsf_mod.Calibration(scene["cal"])
    free = dhpsf_mod.process(frame, cal, max_sigma="none", depth_only=True)
    lim = float(np.nanmedian(free.sigma))
    tight = dhpsf_mod.process(frame, cal, max_sigma=lim, depth_only=True)
    assert dhpsf_mod.Processor(cal, 320, 256, max_sigma="none").config["max_sigma"] < 0
    assert dhpsf_mod.Processor(cal, 320, 256, max_sigma=lim).config["max_sigma"] == pytest.approx(lim)
    nf, nt = np.isfinite(free.depth).sum(), np.isfinite(tight.depth).sum()
    assert 0 < nt < nf
    # a pixel's σ is the weighted mean of valid tiles' σ, each within the limit
    assert (tight.tiles["sigma"][tight.tiles["valid"]] <= np.float32(lim)).all()
    assert (tight.sigma[np.isfinite(tight.sigma)] <= lim * (1 + 1e-6)).all()
