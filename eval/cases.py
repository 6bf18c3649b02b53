#!/usr/bin/python3
"""Writes eval/cases.txt: the benchmark's case matrix and its held-out third.

Run once, before any tuning; the output is committed and never regenerated
to suit a result. Every factor is a shuffled, balanced list (each value an
equal share of the cases), so no factor is correlated with the split by
construction; the held-out third is random.Random(HOLDOUT_SEED).sample.

    /usr/bin/python3 eval/cases.py > eval/cases.txt
"""
import random

N = 36
MATRIX_SEED = 9           # the shuffles of the factor lists
HOLDOUT_SEED = 20261217   # the held-out sample: fixed before any tuning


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
    rng = random.Random(MATRIX_SEED)
    tex = balanced(rng, textures(), N)
    shape = balanced(rng, ["steps", "slant-x", "slant-y", "sphere", "smooth-gentle", "smooth-steep"], N)
    element = balanced(rng, ["A", "B", "C"], N)
    calstep = balanced(rng, [2, 5], N)
    photons = balanced(rng, [500, 2000, 20000], N)
    readn = balanced(rng, [2, 3.5, 5], N)
    bits = balanced(rng, [8, 16], N)
    colour = balanced(rng, ["grey", "grey", "rgb", "bayer"], N)
    flat = balanced(rng, [0, 0, 2], N)
    held = set(random.Random(HOLDOUT_SEED).sample(range(N), N // 3))
    print("# make eval's cases (eval/cases.py, matrix seed %d, held-out seed %d); do not edit" %
          (MATRIX_SEED, HOLDOUT_SEED))
    print("# id split texture shape element cal_step_mm photons read_e bits colour flat_rects seed")
    for i in range(N):
        print("c%02d %s %s %s %s %d %d %g %d %s %d %d" %
              (i, "held" if i in held else "dev", tex[i], shape[i], element[i], calstep[i], photons[i],
               readn[i], bits[i], colour[i], flat[i], 1000 + i))


if __name__ == "__main__":
    main()
