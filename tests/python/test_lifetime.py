"""Reference counts and memory over 1000 calls; two processors in two threads at once."""
import gc
import sys
import threading
import tracemalloc

import numpy as np
import pytest

from conftest import bits, read_pnm

CALLS = 1000


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


@pytest.fixture(scope="module")
def small(dhpsf_mod, scene):
    """A 128x128 crop with 64-px tiles: a few ms a frame, so 1000 calls stay short."""
    cal = dhpsf_mod.Calibration(scene["cal"])
    frame = np.ascontiguousarray(read_pnm(scene["grey8"])[64:192, 96:224])
    return cal, frame


def leak_check(fn, objs=(), calls=CALLS, traced_limit=256 << 10, rss_limit=8 << 20):
    """Runs fn `calls` times after a warm-up; Python-traced and resident memory must stay flat
    and the reference counts of objs unchanged (counted after a collection, so that garbage
    of earlier tests holding them does not count)."""
    for _ in range(20):
        fn()
    gc.collect()
    refs = [sys.getrefcount(o) for o in objs]
    tracemalloc.start()
    traced0, _ = tracemalloc.get_traced_memory()
    rss0 = rss_bytes()
    for _ in range(calls):
        fn()
    gc.collect()
    traced1, _ = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss1 = rss_bytes()
    assert traced1 - traced0 < traced_limit, "Python memory grew by %d bytes" % (traced1 - traced0)
    assert rss1 - rss0 < rss_limit, "resident memory grew by %d bytes" % (rss1 - rss0)
    assert [sys.getrefcount(o) for o in objs] == refs, "reference counts changed"


def test_process_no_leak(dhpsf_mod, small):
    cal, frame = small
    proc = dhpsf_mod.Processor(cal, 128, 128, tile=64, threads=2)
    first = proc.process(frame)
    results = []

    def once():
        r = proc.process(frame)
        results.append(sys.getrefcount(r.depth))

    leak_check(once, (frame, cal, proc))
    # each array is owned by its result only (the getrefcount argument is the other reference)
    assert set(results) == {2}
    r = proc.process(frame)
    for name in ("depth", "confidence", "restored", "tiles"):
        a = getattr(r, name)
        assert sys.getrefcount(a) == 3, name  # the result, `a`, getrefcount's argument
    del a
    assert np.array_equal(bits(r.depth), bits(first.depth))
    d = r.depth
    del r
    gc.collect()
    assert sys.getrefcount(d) == 2 and d.base is None and d.flags.owndata


def test_process_other_inputs_no_leak(dhpsf_mod, small):
    cal, frame = small
    f32 = frame.astype(np.float32)
    rgb = np.stack([frame] * 3, axis=2)
    p1 = dhpsf_mod.Processor(cal, 128, 128, tile=64, threads=1)
    p3 = dhpsf_mod.Processor(cal, 128, 128, tile=64, channels=3, threads=1)
    pb = dhpsf_mod.Processor(cal, 128, 128, tile=64, bayer="BGGR", threads=1)
    lst = frame.tolist()

    def once():
        p1.process(f32)
        p3.process(rgb)
        pb.process(frame)

    leak_check(once, (f32, rgb, frame, cal, p1, p3, pb), calls=300)

    def from_list():  # np.asarray makes int64 of it: refused, the temporary array freed
        with pytest.raises(TypeError):
            p1.process(lst)

    leak_check(from_list, (lst, p1), calls=300)
    leak_check(lambda: dhpsf_mod.process(frame, cal, tile=64, threads=1, depth_only=True), (frame, cal), calls=300)


def test_errors_no_leak(dhpsf_mod, small, scene):
    cal, frame = small
    proc = dhpsf_mod.Processor(cal, 128, 128, tile=64, threads=1)
    bad_dtype = frame.astype(np.int32)
    nan = frame.astype(np.float32)
    nan[3, 3] = np.nan
    flipped = frame[::-1]
    text = open(scene["cal"], "rb").read()
    broken = text.replace(b"samples", b"sample", 1)

    def once():
        for v, exc in ((bad_dtype, TypeError), (nan, ValueError), (flipped, ValueError), (frame[:64], ValueError)):
            try:
                proc.process(v)
            except exc:
                pass
            else:
                raise AssertionError("no error")
        for make, exc in (
            (lambda: dhpsf_mod.Calibration.from_bytes(broken), dhpsf_mod.CalibrationError),
            (lambda: dhpsf_mod.Calibration("/nonexistent/cal.txt"), OSError),
            (lambda: dhpsf_mod.Processor(cal, 128, 128, tile=48), ValueError),
            (lambda: dhpsf_mod.Processor(cal, 128, 128, tile=64, bogus=1), TypeError),
            (lambda: dhpsf_mod.Processor(cal, 32, 128, tile=64), ValueError),
        ):
            try:
                make()
            except exc:
                pass
            else:
                raise AssertionError("no error")

    leak_check(once, (bad_dtype, nan, flipped, cal, proc, frame))


def test_objects_no_leak(dhpsf_mod, small, scene):
    """Calibrations and processors (workspace, worker threads) come and go."""
    cal, frame = small
    text = open(scene["cal"], "rb").read()

    def once():
        c = dhpsf_mod.Calibration.from_bytes(text)
        p = dhpsf_mod.Processor(c, 128, 128, tile=64, threads=2)
        p.process(frame)

    leak_check(once, (cal, text, frame), calls=300)


def test_two_processors_two_threads(dhpsf_mod, scene):
    """Two processors at once in two threads give exactly what each gives alone."""
    cal = dhpsf_mod.Calibration(scene["cal"])
    a = read_pnm(scene["grey8"])
    b = read_pnm(scene["grey16"])
    pa = dhpsf_mod.Processor(cal, 320, 256, threads=2)
    pb = dhpsf_mod.Processor(cal, 320, 256, threads=1, restore_q=2)
    ref_a, ref_b = pa.process(a), pb.process(b)
    out = {"a": [], "b": []}
    errors = []
    start = threading.Barrier(2)

    def worker(key, proc, frame):
        try:
            start.wait()
            for _ in range(8):
                out[key].append(proc.process(frame))
        except Exception as e:  # reported below
            errors.append(e)

    ts = [threading.Thread(target=worker, args=("a", pa, a)), threading.Thread(target=worker, args=("b", pb, b))]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert not errors
    for key, ref in (("a", ref_a), ("b", ref_b)):
        assert len(out[key]) == 8
        for r in out[key]:
            assert np.array_equal(bits(r.depth), bits(ref.depth))
            assert np.array_equal(bits(r.restored), bits(ref.restored))
            assert r.tiles.tobytes() == ref.tiles.tobytes()


def test_one_processor_two_threads(dhpsf_mod, scene):
    """The same processor from two threads: calls take turns (its lock), results unchanged."""
    cal = dhpsf_mod.Calibration(scene["cal"])
    a = read_pnm(scene["grey8"])
    p = dhpsf_mod.Processor(cal, 320, 256, threads=2)
    ref = p.process(a)
    out = []

    def worker():
        for _ in range(5):
            out.append(p.process(a))

    ts = [threading.Thread(target=worker) for _ in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert len(out) == 10
    for r in out:
        assert np.array_equal(bits(r.depth), bits(ref.depth))


def test_gil_released(dhpsf_mod, scene):
    """While a frame is processed, other Python threads run (the GIL is released).

    A Python thread counts while the main thread processes frames back to
    back. With the GIL held across the C call the counter could only move in
    the gaps between calls; the check is that it moves in proportion to the
    time spent inside them: at least a quarter of what it does alone in the
    same wall time (a loose bound for a loaded machine)."""
    import time

    cal = dhpsf_mod.Calibration(scene["cal"])
    a = read_pnm(scene["grey8"])
    p = dhpsf_mod.Processor(cal, 320, 256, threads=1)
    p.process(a)
    stop = threading.Event()
    count = [0]

    def counter():
        while not stop.is_set():
            count[0] += 1
            time.sleep(0.0005)

    # alone
    t = threading.Thread(target=counter)
    t0 = time.perf_counter()
    t.start()
    time.sleep(0.5)
    stop.set()
    t.join()
    alone = count[0] / (time.perf_counter() - t0)
    # beside the processing: sleep-paced, so it needs the GIL only briefly
    stop.clear()
    count[0] = 0
    old = sys.getswitchinterval()
    sys.setswitchinterval(1.0)  # a thread waiting for the GIL waits until the C call gives it up
    try:
        t = threading.Thread(target=counter)
        t.start()
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 0.5:
            p.process(a)
        stop.set()
        t.join()
    finally:
        sys.setswitchinterval(old)
    beside = count[0] / (time.perf_counter() - t0)
    assert beside > alone / 4, (alone, beside)
