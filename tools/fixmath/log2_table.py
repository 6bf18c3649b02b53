#!/usr/bin/env python3
"""The table of src/fixmath.c's log2_q24: log2(1 + t), t in [0, 1), in SEG
segments, each a quadratic c0 + s·(c1 + s·c2) in the segment's own s in
[0, 1) (c0 Q30, c1 Q36, c2 Q42). Each quadratic interpolates at the three
Chebyshev nodes of its segment, then c0 moves by half the error's range
(near-minimax). Prints the C table, then the integer evaluation's error
against math.log2 over every segment (dense) and random 64-bit inputs.
Usage: python3 tools/fixmath/log2_table.py [SEG]"""
import math
import random
import sys

SEG = int(sys.argv[1]) if len(sys.argv) > 1 else 64
SB = SEG.bit_length() - 1


def f(i, s):
    return math.log2(1.0 + (i + s) / SEG)


def fit(i):
    xs = [(1 - math.cos((2 * j + 1) * math.pi / 6)) / 2 for j in range(3)]
    ys = [f(i, x) for x in xs]
    # Lagrange -> monomial coefficients
    c = [0.0, 0.0, 0.0]
    for j in range(3):
        others = [xs[k] for k in range(3) if k != j]
        d = (xs[j] - others[0]) * (xs[j] - others[1])
        c[2] += ys[j] / d
        c[1] += -ys[j] * (others[0] + others[1]) / d
        c[0] += ys[j] * others[0] * others[1] / d
    errs = [f(i, s / 1000.0) - (c[0] + s / 1000.0 * (c[1] + s / 1000.0 * c[2])) for s in range(1001)]
    c[0] += (max(errs) + min(errs)) / 2
    return c


tab = []
for i in range(SEG):
    c = fit(i)
    tab.append((round(c[0] * 2**30), round(c[1] * 2**36), round(c[2] * 2**42)))


def log2_q24(x):
    lz = 64 - x.bit_length()
    e = 63 - lz
    u = (x << (lz + 1)) & (2**64 - 1)
    i = u >> (64 - SB)
    s = (u >> (33 - SB)) & 0x7FFFFFFF
    c0, c1, c2 = tab[i]
    p = (c2 * s) >> 31
    p = (p >> 6) + c1
    p = (p * s) >> 31
    q30 = c0 + (p >> 6)
    return (e << 24) + ((q30 + 32) >> 6)


print("/* tools/fixmath/log2_table.py %d: c0 Q30, c1 Q36, c2 Q42 */" % SEG)
print("static const int32_t LOG2_TAB[%d][3] = {" % SEG)
for k in range(0, SEG, 2):
    print("    " + " ".join("{ %d, %d, %d }," % tab[j] for j in range(k, min(k + 2, SEG))))
print("};")
worst = 0.0
rnd = random.Random(1)
xs = [rnd.getrandbits(rnd.randint(1, 64)) | 1 for _ in range(200000)]
xs += [(1 << 40) + (k << 14) for k in range(1 << 20)]   # every segment densely
xs += [1, 2, 3, 2**63, 2**64 - 1]
for x in xs:
    err = abs(log2_q24(x) / 2**24 - math.log2(x))
    worst = max(worst, err)
print("/* max |error| %.3g (%.2f Q24 steps) over %d inputs */" % (worst, worst * 2**24, len(xs)))
assert all(-2**31 <= v < 2**31 for t in tab for v in t)
