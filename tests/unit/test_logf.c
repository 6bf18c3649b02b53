/* The float build's vectorisable log (src/logf_f32.h) against double
 * precision log: its stated error bound over the whole float range the
 * callers use (every mantissa of the binades around 1, a stride of 61 bit
 * patterns over every other normal float, up to FLT_MAX), zero and denormal
 * inputs (taken as FLT_MIN), and the callers' own arguments, |F|² + ε with
 * |F|² zero, denormal, or below the floor. The header is compiled here with
 * the test's flags; it holds no build-dependent code, so this runs in the
 * fixed build too (the fixed build does not use it). */
#include <float.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "logf_f32.h"
#include "testutil.h"

static float fbits(uint32_t b) { float f; memcpy(&f, &b, sizeof f); return f; }

static double ulp_of(double y)
{
    int e;
    y = fabs(y);
    if (y < FLT_MIN) return ldexp(1.0, -149);
    (void)frexp(y, &e);
    return ldexp(1.0, e - 24);
}

/* the bound of logf_f32.h; returns the error in ulps of the result */
static double check(float x, double *worst_ulp, double *worst_abs)
{
    const double ref = log((double)(x > FLT_MIN ? x : FLT_MIN));
    const double err = fabs((double)dhpsf_logf(x) - ref), u = ulp_of((float)ref);
    if (!(err <= u + 2e-8 && err <= 2.0 * u)) {
        print_message("dhpsf_logf(%a) = %.9g, log = %.9g: error %.3g (%.3f ulp)\n", (double)x,
                      (double)dhpsf_logf(x), ref, err, err / u);
        fail();
    }
    if (err / u > *worst_ulp) *worst_ulp = err / u;
    if (err > *worst_abs) *worst_abs = err;
    return err / u;
}

static void test_logf_range(void **state)
{
    double wu = 0, wa = 0;
    uint64_t b;
    (void)state;
    /* every normal float, stride 61 (odd: every mantissa class is hit) */
    for (b = 0x00800000u; b < 0x7f800000u; b += 61) check(fbits((uint32_t)b), &wu, &wa);
    check(FLT_MAX, &wu, &wa);
    /* every mantissa of [0.5, 2): the split at √2 and the relative error near 1 */
    for (b = 0x3f000000u; b < 0x40000000u; b++) check(fbits((uint32_t)b), &wu, &wa);
    print_message("dhpsf_logf: worst %.3f ulp, %.3g absolute\n", wu, wa);
    assert_true(dhpsf_logf(1.0f) == 0.0f);
}

static void test_logf_small(void **state)
{
    const float lmin = dhpsf_logf(FLT_MIN);
    double wu = 0, wa = 0;
    uint32_t b;
    (void)state;
    /* zero and every denormal: log FLT_MIN, finite */
    assert_true(dhpsf_logf(0.0f) == lmin);
    assert_true(dhpsf_logf(-0.0f) == lmin);
    assert_true(isfinite(lmin) && fabs(lmin - log(FLT_MIN)) < 1e-5);
    for (b = 1; b < 0x00800000u; b += 997) assert_true(dhpsf_logf(fbits(b)) == lmin);
    assert_true(dhpsf_logf(fbits(0x007fffffu)) == lmin);
    /* the callers' arguments: |F|² + ε with ε = 1e-30 (Wiener rings) or
     * 1e-6·peak + 1e-30 (cepstrum), |F|² zero, denormal, or tiny */
    {
        static const float pw[] = { 0.0f, 1e-45f, 1e-40f, 1e-38f, 1e-31f, 1e-30f, 3e-30f, 1e-20f, 1.0f, 1e12f, 4e27f };
        static const float peak[] = { 0.0f, 1.0f, 1e20f, 4e27f };
        size_t i, j;
        for (i = 0; i < sizeof pw / sizeof pw[0]; i++) {
            check(pw[i] + 1e-30f, &wu, &wa);
            for (j = 0; j < sizeof peak / sizeof peak[0]; j++) check(pw[i] + (1e-6f * peak[j] + 1e-30f), &wu, &wa);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_logf_range),
        cmocka_unit_test(test_logf_small),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
