/* Integer elementary functions (see fixmath.h). Constants were computed
 * once with Python's math module: the log2 table by
 * tools/fixmath/log2_table.py, the reciprocal's seeds by
 * tools/fixmath/recip_seed.py, the exp2 polynomial by least squares on 2001
 * points, CORDIC angles atan(2^-i)/(2π)·2^32, gain Π 1/√(1+2^-2i). */
#include "fixmath.h"

/* log2(1 + t), t in [0, 1), in 64 segments of t (fixmath.h
 * dhpsf_log2_q24): a quadratic in the segment's own s in [0, 1) each,
 * near-minimax (Chebyshev nodes, centred error), c0 Q30, c1 Q36, c2 Q42. Two
 * multiplies a call where the degree-8 polynomial over the whole octave took
 * eight, for a smaller error; 768 bytes. */
const int32_t dhpsf_log2_tab[64][3] = {
    { 60, 1549012277, -762596344 }, { 24017314, 1525183398, -739488205 },
    { 47667878, 1502076515, -717414711 }, { 70962781, 1479659304, -696315001 },
    { 93912561, 1457901344, -676132630 }, { 116527296, 1436773977, -656815180 },
    { 138816629, 1416250180, -638313925 }, { 160789790, 1396304455, -620583525 },
    { 182455624, 1376912719, -603581742 }, { 203822609, 1358052208, -587269194 },
    { 224898878, 1339701389, -571609123 }, { 245692236, 1321839877, -556567190 },
    { 266210177, 1304448360, -542111285 }, { 286459902, 1287508528, -528211357 },
    { 306448333, 1271003011, -514839257 }, { 326182127, 1254915319, -501968594 },
    { 345667691, 1239229783, -489574606 }, { 364911192, 1223931513, -477634043 },
    { 383918570, 1209006340, -466125053 }, { 402695551, 1194440781, -455027087 },
    { 421247652, 1180221993, -444320801 }, { 439580196, 1166337740, -433987980 },
    { 457698320, 1152776352, -424011453 }, { 475606981, 1139526697, -414375026 },
    { 493310968, 1126578149, -405063414 }, { 510814904, 1113920559, -396062180 },
    { 528123263, 1101544230, -387357683 }, { 545240364, 1089439890, -378937021 },
    { 562170390, 1077598670, -370787986 }, { 578917385, 1066012084, -362899021 },
    { 595485264, 1054672006, -355259175 }, { 611877819, 1043570651, -347858069 },
    { 628098721, 1032700561, -340685858 }, { 644151527, 1022054583, -333733200 },
    { 660039686, 1011625857, -326991224 }, { 675766542, 1001407800, -320451503 },
    { 691335336, 991394094, -314106026 }, { 706749214, 981578667, -307947178 },
    { 722011228, 971955690, -301967710 }, { 737124343, 962519557, -296160724 },
    { 752091435, 953264879, -290519648 }, { 766915299, 944186471, -285038222 },
    { 781598650, 935279346, -279710478 }, { 796144127, 926538701, -274530724 },
    { 810554296, 917959912, -269493530 }, { 824831650, 909538524, -264593712 },
    { 838978616, 901270246, -259826318 }, { 852997553, 893150939, -255186621 },
    { 866890758, 885176613, -250670099 }, { 880660466, 877343419, -246272432 },
    { 894308854, 869647644, -241989484 }, { 907838040, 862085703, -237817300 },
    { 921250089, 854654135, -233752094 }, { 934547012, 847349597, -229790239 },
    { 947730767, 840168860, -225928261 }, { 960803267, 833108802, -222162831 },
    { 973766372, 826166408, -218490758 }, { 986621897, 819338760, -214908980 },
    { 999371615, 812623036, -211414562 }, { 1012017253, 806016507, -208004684 },
    { 1024560495, 799516531, -204676643 }, { 1037002988, 793120551, -201427840 },
    { 1049346336, 786826091, -198255779 }, { 1061592107, 780630752, -195158062 },
};
/* max |error| 8.64e-08 (1.45 Q24 steps) over 1248581 inputs */

/* The reciprocal's seeds (fixmath.h dhpsf_recip_q30): 2/(a + b) of each
 * of 128 intervals of [1/2, 1), the best constant there. */
/* tools/fixmath/recip_seed.py: (y0 - 2^30) >> 15 */
const uint16_t dhpsf_recip_seed[128] = {
    32513, 32009, 31513, 31024, 30542, 30068, 29601, 29141, 28687, 28240, 27800, 27365,
    26937, 26515, 26099, 25689, 25285, 24886, 24492, 24104, 23721, 23343, 22970, 22602,
    22239, 21881, 21527, 21178, 20833, 20493, 20157, 19825, 19497, 19174, 18854, 18538,
    18227, 17918, 17614, 17313, 17016, 16722, 16432, 16145, 15862, 15581, 15304, 15030,
    14760, 14492, 14227, 13965, 13706, 13450, 13197, 12946, 12699, 12454, 12211, 11971,
    11734, 11499, 11267, 11037, 10809, 10584, 10361, 10140, 9922, 9706, 9492, 9280,
    9070, 8863, 8657, 8454, 8252, 8052, 7855, 7659, 7465, 7273, 7083, 6894,
    6708, 6523, 6340, 6158, 5978, 5800, 5624, 5449, 5276, 5104, 4934, 4765,
    4598, 4432, 4268, 4105, 3944, 3784, 3625, 3468, 3312, 3158, 3004, 2852,
    2702, 2552, 2404, 2258, 2112, 1967, 1824, 1682, 1541, 1401, 1263, 1125,
    989, 854, 719, 586, 454, 323, 193, 64,
};
/* worst relative error 9.19e-10 over 5407 denominators */

/* 2^-t − 1, t in [0, 1) Q30: c1·t + ... + c6·t^6. */
static const int32_t EXP2_POLY[6] = { -744261006, 257939207, -59584173, 10288817, -1372013, 118259 };

int32_t dhpsf_exp2_neg_q30(uint32_t t_q16)
{
    uint32_t ip = t_q16 >> 16;
    int64_t t = (int64_t)(t_q16 & 0xffffu) << 14, acc;
    int k;
    if (ip >= 31) return 0;
    acc = EXP2_POLY[5];
    for (k = 4; k >= 0; k--) acc = ((acc * t) >> 30) + EXP2_POLY[k];
    acc = ((acc * t) >> 30) + ((int64_t)1 << 30);  /* 2^-frac, Q30 */
    return (int32_t)(acc >> ip);
}

/* atan(2^-i) as binary angles. */
static const uint32_t CORDIC_ANGLE[30] = {
    536870912u, 316933406u, 167458907u, 85004756u, 42667331u, 21354465u, 10679838u, 5340245u,
    2670163u, 1335087u, 667544u, 333772u, 166886u, 83443u, 41722u, 20861u, 10430u, 5215u,
    2608u, 1304u, 652u, 326u, 163u, 81u, 41u, 20u, 10u, 5u, 3u, 1u
};
#define CORDIC_GAIN_Q30 652032874   /* Π 1/√(1+2^-2i) */

uint32_t dhpsf_atan2_bam(int32_t y, int32_t x)
{
    int64_t xx = x, yy = y, t;
    uint32_t a = 0;
    int i;
    if (x == 0 && y == 0) return 0;
    /* rotate into the right half-plane first */
    if (xx < 0) { xx = -xx; yy = -yy; a = 0x80000000u; }
    /* scale up small vectors so the iterations keep their precision */
    while ((xx < ((int64_t)1 << 40)) && (yy < ((int64_t)1 << 40)) && (yy > -((int64_t)1 << 40))) { xx *= 2; yy *= 2; }
    for (i = 0; i < 30; i++) {
        if (yy > 0) {
            t = xx + (yy >> i); yy = yy - (xx >> i); xx = t; a += CORDIC_ANGLE[i];
        } else {
            t = xx - (yy >> i); yy = yy + (xx >> i); xx = t; a -= CORDIC_ANGLE[i];
        }
    }
    return a;
}

void dhpsf_sincos_q30(uint32_t angle, int32_t *c, int32_t *s)
{
    int64_t x = CORDIC_GAIN_Q30, y = 0, t;
    int32_t z;
    int i, flip = 0;
    /* fold into [-90°, 90°] */
    if (angle > 0x40000000u && angle < 0xc0000000u) { angle += 0x80000000u; flip = 1; }
    z = (int32_t)angle;
    for (i = 0; i < 30; i++) {
        if (z >= 0) {
            t = x - (y >> i); y = y + (x >> i); x = t; z -= (int32_t)CORDIC_ANGLE[i];
        } else {
            t = x + (y >> i); y = y - (x >> i); x = t; z += (int32_t)CORDIC_ANGLE[i];
        }
    }
    if (flip) { x = -x; y = -y; }
    *c = dhpsf_sat32(x);
    *s = dhpsf_sat32(y);
}

uint32_t dhpsf_isqrt64(uint64_t x)
{
    uint64_t r = 0, bit = (uint64_t)1 << 62;
    while (bit > x) bit >>= 2;
    while (bit) {
        if (x >= r + bit) { x -= r + bit; r = (r >> 1) + bit; } else r >>= 1;
        bit >>= 2;
    }
    return (uint32_t)r;
}

uint32_t dhpsf_q_to_f32bits(int64_t v, int frac)
{
    uint32_t sign = 0, mant;
    uint64_t u;
    int e, sh;
    if (v == 0) return 0;
    if (v < 0) { sign = 0x80000000u; u = (uint64_t)(-v); } else u = (uint64_t)v;
    e = 63 - dhpsf_clz64(u);               /* value = u·2^-frac, leading bit 2^(e-frac) */
    sh = e - 23;                           /* keep 24 significant bits */
    if (sh > 0) {
        uint64_t rem = u & (((uint64_t)1 << sh) - 1), half = (uint64_t)1 << (sh - 1);
        u >>= sh;
        if (rem > half || (rem == half && (u & 1))) u++;
        if (u >> 24) { u >>= 1; e++; }
    } else {
        u <<= -sh;
    }
    e = e - frac + 127;
    if (e >= 255) return sign | 0x7f800000u;
    if (e <= 0) return sign;               /* too small for a normal: flush to zero */
    mant = (uint32_t)u & 0x7fffffu;
    return sign | ((uint32_t)e << 23) | mant;
}

int32_t dhpsf_f32bits_to_q(uint32_t bits, int frac, int *ok)
{
    int e = (int)((bits >> 23) & 0xffu), sh;
    uint64_t m;
    int64_t v;
    if (ok) *ok = 1;
    if (e == 255) { if (ok) *ok = 0; return 0; }
    if (e == 0) return 0;                  /* zero and subnormals */
    m = (uint64_t)((bits & 0x7fffffu) | 0x800000u);
    sh = e - 127 - 23 + frac;              /* value·2^frac = m·2^sh */
    if (sh >= 40) { if (ok) *ok = 0; v = INT64_MAX / 2; }
    else if (sh >= 0) v = (int64_t)(m << sh);
    else if (sh > -64) v = (int64_t)((m + ((uint64_t)1 << (-sh - 1))) >> (-sh));
    else v = 0;
    if (v > INT32_MAX) { if (ok) *ok = 0; v = INT32_MAX; }
    return (int32_t)((bits >> 31) ? -v : v);
}

