/* Integer helpers of the fixed build that the golden vectors do not pin on
 * their own: the Newton reciprocal that replaced the Wiener gain's 64-bit
 * division (fixmath.c), against the exact quotient it stands for. */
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_recip_q30),
        cmocka_unit_test(test_gain_matches_division),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
