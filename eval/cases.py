#!/usr/bin/python3
"""Writes make eval's case matrices and their held-out thirds.

Run once per set, before any tuning; the output is committed and never
regenerated to suit a result. Every factor is a shuffled, balanced list
(each value an equal share of the cases), so no factor is correlated with
the split by construction; the held-out third is random.Random(seed).sample
with the set's own held-out seed.

    /usr/bin/python3 eval/cases.py > eval/cases.txt             # 36 cases, 640x448
    /usr/bin/python3 eval/cases.py 1080 > eval/cases1080.txt    # 12 cases, 1920x1080

The 1080 set (issue 18: a real sensor's size as a factor) draws 12 of the
18 textures without repeats and has its own matrix and held-out seeds; the
640x448 set's seeds and output are unchanged by it.
"""
import random
import sys

SETS = {
    # name: cases, matrix seed (the shuffles), held-out seed (fixed before any tuning), id prefix, size
    "640": {"n": 36, "matrix": 9, "holdout": 20261217, "prefix": "c", "size": None, "seed0": 1000},
    "1080": {"n": 12, "matrix": 1080, "holdout": 20261222, "prefix": "f", "size": "1920x1080", "seed0": 2000},
}


def textures():
    names = []
    with open("eval/textures.txt") as f:
        for line in f:
            if line.strip() and not line.startswith("#"):
                names.append(line.split()[0])
    return names


def balanced(rng, values, n):
    out = [values[i % len(values)] for i in range(n)]
    rng.shuffle(out)
    return out


def main():
    name = sys.argv[1] if len(sys.argv) > 1 else "640"
    if name not in SETS:
        sys.exit("usage: eval/cases.py [%s]" % "|".join(SETS))
    st = SETS[name]
    n = st["n"]
    rng = random.Random(st["matrix"])
    tex = textures()
    if n < len(tex):  # fewer cases than textures: a random subset, each texture at most once
        tex = rng.sample(tex, n)
    tex = balanced(rng, tex, n)
    shape = balanced(rng, ["steps", "slant-x", "slant-y", "sphere", "smooth-gentle", "smooth-steep"], n)
    element = balanced(rng, ["A", "B", "C"], n)
    calstep = balanced(rng, [2, 5], n)
    photons = balanced(rng, [500, 2000, 20000], n)
    readn = balanced(rng, [2, 3.5, 5], n)
    bits = balanced(rng, [8, 16], n)
    colour = balanced(rng, ["grey", "grey", "rgb", "bayer"], n)
    flat = balanced(rng, [0, 0, 2], n)
    held = set(random.Random(st["holdout"]).sample(range(n), n // 3))
    if st["size"] is None:
        print("# make eval's cases (eval/cases.py, matrix seed %d, held-out seed %d); do not edit" %
              (st["matrix"], st["holdout"]))
        print("# id split texture shape element cal_step_mm photons read_e bits colour flat_rects seed")
    else:
        print("# make eval's %s cases (eval/cases.py %s, matrix seed %d, held-out seed %d); do not edit" %
              (st["size"], name, st["matrix"], st["holdout"]))
        print("# id split texture shape element cal_step_mm photons read_e bits colour flat_rects seed size")
    for i in range(n):
        line = "%s%02d %s %s %s %s %d %d %g %d %s %d %d" % (
            st["prefix"], i, "held" if i in held else "dev", tex[i], shape[i], element[i], calstep[i],
            photons[i], readn[i], bits[i], colour[i], flat[i], st["seed0"] + i)
        print(line + (" " + st["size"] if st["size"] else ""))


if __name__ == "__main__":
    main()
