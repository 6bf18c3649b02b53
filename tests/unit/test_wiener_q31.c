/* The fixed build's Wiener gain in vector lanes (src/wiener_q31.c: NEON on
 * aarch64, AVX2 on x86-64 CPUs with it) against its scalar code, bit for
 * bit: random phase tables, Ĥ0 factors, spectra and per-ring 1/SNR over
 * their whole ranges (CORDIC's overshoot past 2^30 included; 1/SNR up to the
 * closed rings' 2^30 Q20, whose denominators need halving), a fixed 1/SNR
 * too; the gains and the peak of the filtered spectrum must be identical.
 * Compiled with the core's arithmetic (mk/fft_q31.mk); the float build
 * checks that it is one and passes. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "internal.h"
#include "testutil.h"

#if DHPSF_FIXED
static int32_t range(tu_rng *g, int64_t lo, int64_t hi) { return (int32_t)(lo + (int64_t)(tu_rng_u64(g) % (uint64_t)(hi - lo + 1))); }

static void test_vector_gain_is_scalar(void **state)
{
    tu_calib tc;
    tu_ws ws;
    dhpsf_config cfg;
    dhpsf_ctx *ctx;
    tu_rng g;
    int32_t *fv;
    int trial, c, k, m, nh, worst = 0;
    long bins = 0;
    (void)state;
    tu_calib_default(&tc);
    cfg = tu_config(256, 64, 4);
    ctx = tu_ctx_new(&ws, &cfg, &tc.cal, NULL);
    assert_non_null(ctx);
    m = ctx->m;
    nh = ctx->nh;
    fv = (int32_t *)tu_xmalloc(sizeof(int32_t) * (size_t)m);
    tu_rng_seed(&g, 19);
    for (trial = 0; trial < 40; trial++) {
        const int64_t cmax = ((int64_t)1 << 30) + 16;   /* CORDIC overshoots 2^30 by a few units */
        for (k = 0; k < m; k++) {
            ctx->s.cos_a[k] = range(&g, -cmax, cmax);
            ctx->s.sin_a[k] = range(&g, -cmax, cmax);
            ctx->g_m[k] = trial % 4 == 0 ? (1 << 30) : range(&g, 0, (int64_t)1 << 30);
        }
        for (k = 0; k < DHPSF_RINGS; k++)
            ctx->s.ring_isnr[k] = (trial % 3 == 0 && k % 2) ? DHPSF_ISNR_MAX_Q20 : range(&g, DHPSF_MODEL_FLOOR_Q20, DHPSF_ISNR_MAX_Q20);
        for (k = 0; k < m * nh; k++) {
            ctx->s.spec[k].r = range(&g, INT32_MIN, INT32_MAX);
            ctx->s.spec[k].i = range(&g, INT32_MIN, INT32_MAX);
        }
        ctx->inv_snr = trial % 5 == 4 ? range(&g, 1, INT32_MAX) : 0;
        for (c = 0; c < nh; c++) {
            const int32_t cb = range(&g, -cmax, cmax), sb = range(&g, -cmax, cmax);
            const int32_t gn = trial % 4 == 1 ? (1 << 30) : range(&g, 0, (int64_t)1 << 30);
            uint64_t pv, ps;
            ctx->s.gain_peak = (uint64_t)trial;
            dhpsf_wiener_column(ctx, c, cb, sb, gn);
            pv = ctx->s.gain_peak;
            memcpy(fv, ctx->s.logp + (size_t)c * m, sizeof(int32_t) * (size_t)m);
            ctx->s.gain_peak = (uint64_t)trial;
            dhpsf_wiener_column_scalar(ctx, c, cb, sb, gn);
            ps = ctx->s.gain_peak;
            for (k = 0; k < m; k++) {
                if (fv[k] != ctx->s.logp[(size_t)c * m + k]) {
                    if (worst < 5)
                        print_error("trial %d column %d bin %d: vector %d, scalar %d\n", trial, c, k, fv[k],
                                    ctx->s.logp[(size_t)c * m + k]);
                    worst++;
                }
                bins++;
            }
            assert_true(pv == ps);
        }
    }
    print_message("%ld bins, %d gains differing from the scalar code\n", bins, worst);
    assert_int_equal(worst, 0);
    free(fv);
    tu_ws_free(&ws);
}
#else
static void test_vector_gain_is_scalar(void **state)
{
    (void)state;
    assert_false(tu_fixed());
    print_message("float build: no fixed-point gain here\n");
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_vector_gain_is_scalar),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
