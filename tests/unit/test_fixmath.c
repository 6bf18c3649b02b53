/* Integer helpers of the fixed build that the golden vectors do not pin on
 * their own: the Newton reciprocal that replaced the Wiener gain's 64-bit
 * division (fixmath.c), against the exact quotient it stands for; the table
 * log2 against libm's, over every segment of its table and the whole range. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fixmath.h"
#include "testutil.h"

/* 2^62 / (den · 2^k) exactly, as a double (ample for a 2^-28 check). */
static double exact(uint32_t den, int k) { return 4611686018427387904.0 / ((double)den * (double)((uint64_t)1 << k)); }

static void check(uint32_t den, double *worst)
{
    int k;
    uint32_t y = dhpsf_recip_q30(den, &k);
    double e = exact(den, k), rel = ((double)y - e) / e;
    if (rel < 0) rel = -rel;
    if (rel > *worst) *worst = rel;
    assert_true(k >= 0 && k <= 31);
    assert_true(y > (1u << 30) - 4 && y <= (1u << 31));
}

static void test_recip_q30(void **state)
{
    tu_rng g;
    double worst = 0;
    int i;
    (void)state;
    for (i = 0; i <= 31; i++) {
        check(1u << i, &worst);
        if (i > 1) { check((1u << i) - 1, &worst); check((1u << i) + 1, &worst); }
    }
    check(3, &worst);
    check(2147483647u, &worst);
    tu_rng_seed(&g, 42);
    for (i = 0; i < 200000; i++) check((uint32_t)(tu_rng_u64(&g) % 2147483648u) + 1, &worst);
    print_message("recip_q30: worst relative error %.3g (bound 2^-28 = 3.7e-9)\n", worst);
    assert_true(worst < 3.7e-9);
}

/* The Wiener gain's use: g = h·2^22 / den within one Q22 step per 2^28. */
static void test_gain_matches_division(void **state)
{
    tu_rng g;
    int i;
    (void)state;
    tu_rng_seed(&g, 7);
    for (i = 0; i < 200000; i++) {
        const int64_t h = (int64_t)(tu_rng_u64(&g) % ((uint64_t)1 << 31)) - ((int64_t)1 << 30);
        const int64_t den = ((h * h) >> 30) + 1073 + (int64_t)(tu_rng_u64(&g) % ((uint64_t)1 << 30));
        const int64_t want = (h * ((int64_t)1 << 22)) / den;
        int k;
        const uint64_t y = dhpsf_recip_q30((uint32_t)den, &k);
        const uint64_t ah = (uint64_t)(h < 0 ? -h : h);
        int64_t got = (int64_t)((ah * y) >> (40 - k)), d;
        if (h < 0) got = -got;
        d = got > want ? got - want : want - got;
        assert_true(d <= 1 + (want < 0 ? -want : want) / 100000000);
    }
}

/* |log2_q24(x)/2^24 − log2 x| < 1e-7 (fixmath.h); the worst is printed */
static void check_log2(uint64_t x, double *worst)
{
    const double e = fabs((double)dhpsf_log2_q24(x) / 16777216.0 - log2((double)x));
    if (e > *worst) *worst = e;
}

static void test_log2_q24(void **state)
{
    tu_rng g;
    double worst = 0;
    uint64_t k;
    int i;
    (void)state;
    assert_int_equal(dhpsf_log2_q24(0), 0);
    /* every segment densely, at a large exponent (all mantissa bits live) */
    for (k = 0; k < ((uint64_t)1 << 20); k++) check_log2(((uint64_t)1 << 52) + (k << 32) + (k & 0xffff), &worst);
    for (i = 0; i < 64; i++) {
        check_log2((uint64_t)1 << i, &worst);
        if (i > 0) check_log2(((uint64_t)1 << i) - 1 + ((uint64_t)1 << i), &worst);
    }
    check_log2(UINT64_MAX, &worst);
    check_log2(3, &worst);
    tu_rng_seed(&g, 11);
    for (i = 0; i < 200000; i++) check_log2((tu_rng_u64(&g) >> (tu_rng_u64(&g) % 64)) | 1, &worst);
    print_message("log2_q24: worst absolute error %.3g (%.2f Q24 steps; bound 1e-7)\n", worst, worst * 16777216.0);
    assert_true(worst < 1e-7);
    /* monotone: no step down between neighbours (the segments join) */
    for (k = 1; k < 4096; k++) assert_true(dhpsf_log2_q24(k + 1) >= dhpsf_log2_q24(k));
    for (k = 0; k < ((uint64_t)1 << 16); k++) {
        const uint64_t x = ((uint64_t)1 << 40) + (k << 24) - 1;
        assert_true(dhpsf_log2_q24(x + 1) >= dhpsf_log2_q24(x));
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recip_q30),
        cmocka_unit_test(test_gain_matches_division),
        cmocka_unit_test(test_log2_q24),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
