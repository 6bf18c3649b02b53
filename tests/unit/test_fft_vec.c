/* The float build's vectorised transforms (src/fft_vec_f32.c) against
 * KissFFT, the scalar reference, on every supported shape class: forward
 * 2-D, inverse 2-D and the partial cepstrum inverse, random data, relative
 * error bounds of single-precision FFTs (CMSIS-DSP's f32 class, ~120 dB).
 * Where the build has no vector path (fixed build, a target without SIMD)
 * the test checks that, and passes. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "fft.h"
#include "testutil.h"

#if DHPSF_FFT_VEC
static double rel_err_cpx(const dhpsf_cpx *a, const dhpsf_cpx *b, size_t n)
{
    double e = 0, s = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        double dr = (double)a[i].r - b[i].r, di = (double)a[i].i - b[i].i;
        e += dr * dr + di * di;
        s += (double)b[i].r * b[i].r + (double)b[i].i * b[i].i;
    }
    return sqrt(e / (s > 0 ? s : 1));
}

static double rel_err(const float *a, const float *b, size_t n)
{
    double e = 0, s = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        double d = (double)a[i] - b[i];
        e += d * d;
        s += (double)b[i] * b[i];
    }
    return sqrt(e / (s > 0 ? s : 1));
}

static void check_shape(const dhpsf_fft_vec_ops *ops, int m, int n, int r)
{
    const int nh = n / 2 + 1, w = 2 * r + 1;
    size_t bytes = dhpsf_fft2_plan_bytes(m, n);
    void *mem = tu_xmalloc(bytes + 64);
    dhpsf_fft2 f;
    float *tile = (float *)tu_xmalloc(sizeof(float) * (size_t)m * n);
    float *back_v = (float *)tu_xmalloc(sizeof(float) * (size_t)m * n);
    float *back_k = (float *)tu_xmalloc(sizeof(float) * (size_t)m * n);
    dhpsf_cpx *rowspec = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * (size_t)m * nh);
    dhpsf_cpx *sv = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * (size_t)m * nh);
    dhpsf_cpx *sk = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * (size_t)m * nh);
    float *L = (float *)tu_xmalloc(sizeof(float) * (size_t)m * nh);
    float *cv = (float *)tu_xmalloc(sizeof(float) * (size_t)w * w);
    float *ck = (float *)tu_xmalloc(sizeof(float) * (size_t)w * w);
    dhpsf_cpx *colbuf = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * 2 * (size_t)m);
    dhpsf_cpx *rows = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * (size_t)w * nh);
    float *rowout = (float *)tu_xmalloc(sizeof(float) * (size_t)n);
    void *vec;
    tu_rng g;
    size_t i;
    double e_fwd, e_inv, e_sym;
    assert_true(bytes > 0);
    assert_int_equal(dhpsf_fft2_init(&f, m, n, (char *)mem + 16 - (uintptr_t)mem % 16, bytes), 0);
    assert_non_null(f.vec);
    vec = f.vec;
    ops->init(&f, vec);
    f.vops = ops;
    tu_rng_seed(&g, (uint64_t)(m * 7919 + n));
    for (i = 0; i < (size_t)m * n; i++) tile[i] = (float)(tu_rng_uniform(&g) - 0.5);
    dhpsf_fft2_forward(&f, tile, rowspec, sv);
    f.vec = NULL;
    dhpsf_fft2_forward(&f, tile, rowspec, sk);
    e_fwd = rel_err_cpx(sv, sk, (size_t)m * nh);
    /* inverse of the (Hermitian) spectrum: back to m·n·tile */
    dhpsf_fft2_inverse(&f, sk, rowspec, back_k);
    f.vec = vec;
    dhpsf_fft2_inverse(&f, sk, rowspec, back_v);
    e_inv = rel_err(back_v, back_k, (size_t)m * n);
    for (i = 0; i < (size_t)m * n; i++) back_k[i] /= (float)m * (float)n;
    assert_true(rel_err(back_k, tile, (size_t)m * n) < 1e-5);
    /* a point-symmetric real spectrum: the log power of this one */
    for (i = 0; i < (size_t)m * nh; i++) L[i] = logf(sk[i].r * sk[i].r + sk[i].i * sk[i].i + 1e-12f);
    dhpsf_fft2_inverse_sym_partial(&f, L, r, colbuf, rows, rowout, cv);
    f.vec = NULL;
    dhpsf_fft2_inverse_sym_partial(&f, L, r, colbuf, rows, rowout, ck);
    e_sym = rel_err(cv, ck, (size_t)w * w);
    print_message("%d lanes %4dx%-4d r=%2d  forward %.2e  inverse %.2e  cepstrum %.2e\n", ops->lanes, m, n, r, e_fwd, e_inv, e_sym);
    (void)0;
    /* single precision on both sides: ~1e-7 per stage, log2(mn) stages */
    assert_true(e_fwd < 2e-6);
    assert_true(e_inv < 2e-6);
    assert_true(e_sym < 2e-5);
    free(mem); free(tile); free(back_v); free(back_k); free(rowspec); free(sv); free(sk); free(L);
    free(cv); free(ck); free(colbuf); free(rows); free(rowout);
}

static void shapes(const dhpsf_fft_vec_ops *ops)
{
    check_shape(ops, 32, 32, 5);
    check_shape(ops, 64, 32, 7);
    check_shape(ops, 32, 64, 7);
    check_shape(ops, 128, 128, 20);
    check_shape(ops, 256, 256, 22);
    check_shape(ops, 256, 64, 13);
    check_shape(ops, 512, 128, 40);
    check_shape(ops, 1024, 32, 9);
    check_shape(ops, 32, 1024, 9);
}

/* Every variant this build has; the 8-lane one where the CPU runs AVX. */
static void test_shapes(void **state)
{
    const dhpsf_fft_vec_ops *ops;
    int i;
    (void)state;
    if (tu_fixed()) { /* this file was compiled for the float layout */
        print_message("fixed build: KissFFT only\n");
        return;
    }
    for (i = 0; (ops = dhpsf_fft2_vec_variant(i)) != NULL; i++) shapes(ops);
    assert_true(i >= 1);
}
#else
static void test_shapes(void **state)
{
    dhpsf_fft2 f;
    static char mem[1 << 16];
    (void)state;
    if (tu_fixed()) return;   /* the fixed build's vector transforms: test_fft_q31 */
    assert_null(dhpsf_fft2_vec_variant(0));
    assert_int_equal(dhpsf_fft2_init(&f, 32, 32, mem + 16 - (uintptr_t)mem % 16, sizeof mem - 16), 0);
    assert_null(f.vec);
    print_message("no vector transforms in this build (%s): KissFFT only\n", dhpsf_arithmetic());
}
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shapes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
