#!/usr/bin/env python3
"""The seed table of src/fixmath.h's dhpsf_recip_q30: for x = den·2^clz in
[2^31, 2^32), 128 intervals by the 7 bits below the leading one; each seed is
2^62·2/(a + b) for its interval [a, b), the constant that minimises the
largest |1 − x·y0| there ((b − a)/(b + a) < 2^-8), stored as (y0 − 2^30) >> 15.
Two Newton steps then square the error twice (2^-16, 2^-32; the Q30
truncations bound it at a few 2^-31). Prints the C table, then the worst
relative error of the integer evaluation over every interval (dense).
Usage: python3 tools/fixmath/recip_seed.py"""
N = 128
seeds = []
for i in range(N):
    a = 2**31 + i * 2**24
    b = a + 2**24
    y0 = round(2**62 * 2 / (a + b))
    seeds.append((y0 - 2**30 + 2**14) >> 15)


def recip(den):
    sh = 32 - den.bit_length()
    x = den << sh
    y = 2**30 + (seeds[(x >> 24) & (N - 1)] << 15)
    for _ in range(2):
        xy = (x * y) >> 32
        y = (y * ((2 << 30) - xy)) >> 30
    return y, sh


print("/* tools/fixmath/recip_seed.py: (y0 - 2^30) >> 15 */")
print("const uint16_t dhpsf_recip_seed[%d] = {" % N)
for k in range(0, N, 12):
    print("    " + " ".join("%d," % v for v in seeds[k:k + 12]))
print("};")
worst = 0.0
dens = [1, 2, 3, 2**31, 2**31 - 1] + [2**31 + j * 4099 for j in range(2**31 // 4099)][::97]
for d in dens:
    y, k = recip(d)
    exact = 2**62 / (d * 2**k)
    worst = max(worst, abs(y - exact) / exact)
print("/* worst relative error %.3g over %d denominators */" % (worst, len(dens)))
assert all(0 <= v < 65536 for v in seeds)
