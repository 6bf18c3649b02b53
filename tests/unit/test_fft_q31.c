/* The fixed build's vectorised transforms (src/fft_vec_q31_tmpl.h: NEON on
 * aarch64, SSE4.1 and AVX2 on x86-64, every variant the CPU runs) against the scalar KissFFT Q31 path they
 * replace: forward 2-D, inverse 2-D and the partial cepstrum inverse on
 * every shape class, random and full-scale data. They are built to do
 * KissFFT's operations lane by lane, so the bound is bit for bit (maximum
 * absolute error 0, the golden vectors' own rule); both are also measured
 * against a double-precision DFT, CMSIS-DSP style: SNR floor and maximum
 * absolute error in Q31 steps. Compiled with the core's arithmetic
 * (mk/fft_q31.mk); in the float build, and where the fixed build has no
 * vector path, it checks that and passes. */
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

#if DHPSF_FIXED && DHPSF_FFT_VEC_Q31
static int64_t max_abs_diff(const int32_t *a, const int32_t *b, size_t n)
{
    int64_t e = 0;
    size_t i;
    for (i = 0; i < n; i++) {
        int64_t d = (int64_t)a[i] - b[i];
        if (d < 0) d = -d;
        if (d > e) e = d;
    }
    return e;
}

/* The exact forward transform of the tile divided by m·n (the fixed
 * scaling), in the transposed half-spectrum layout; separable DFT in double. */
static void ref_forward(const int32_t *tile, int m, int n, double *re, double *im)
{
    const int nh = n / 2 + 1;
    double *rr = (double *)tu_xmalloc(sizeof(double) * (size_t)m * nh);
    double *ri = (double *)tu_xmalloc(sizeof(double) * (size_t)m * nh);
    int r, c, x, k;
    for (r = 0; r < m; r++)
        for (c = 0; c < nh; c++) {
            double sr = 0, si = 0;
            for (x = 0; x < n; x++) {
                const double a = -2.0 * M_PI * (double)((long)c * x % n) / n;
                sr += tile[(size_t)r * n + x] * cos(a);
                si += tile[(size_t)r * n + x] * sin(a);
            }
            rr[(size_t)r * nh + c] = sr;
            ri[(size_t)r * nh + c] = si;
        }
    for (c = 0; c < nh; c++)
        for (k = 0; k < m; k++) {
            double sr = 0, si = 0;
            for (r = 0; r < m; r++) {
                const double a = -2.0 * M_PI * (double)((long)k * r % m) / m, co = cos(a), s = sin(a);
                sr += rr[(size_t)r * nh + c] * co - ri[(size_t)r * nh + c] * s;
                si += rr[(size_t)r * nh + c] * s + ri[(size_t)r * nh + c] * co;
            }
            re[(size_t)c * m + k] = sr / ((double)m * n);
            im[(size_t)c * m + k] = si / ((double)m * n);
        }
    free(rr);
    free(ri);
}

/* SNR (dB) and maximum absolute error (Q31 steps) of spec against the reference */
static void ref_error(const dhpsf_cpx *spec, const double *re, const double *im, size_t count, double *snr, double *maxe)
{
    double s = 0, e = 0, mx = 0;
    size_t i;
    for (i = 0; i < count; i++) {
        const double dr = spec[i].r - re[i], di = spec[i].i - im[i];
        s += re[i] * re[i] + im[i] * im[i];
        e += dr * dr + di * di;
        if (fabs(dr) > mx) mx = fabs(dr);
        if (fabs(di) > mx) mx = fabs(di);
    }
    *snr = 10.0 * log10(s / (e > 0 ? e : 1e-300));
    *maxe = mx;
}

enum { RANDOM, FULL_SCALE, IMPULSE };

static void fill(int32_t *tile, size_t count, int kind, tu_rng *g)
{
    size_t i;
    for (i = 0; i < count; i++) {
        if (kind == RANDOM) tile[i] = (int32_t)((tu_rng_uniform(g) - 0.5) * 2147483646.0);
        /* the pipeline's full scale: tiles peak just below 2^30 (tile_q31.c),
         * the headroom KissFFT's stages need to stay clear of overflow */
        else if (kind == FULL_SCALE) tile[i] = (tu_rng_u64(g) & 1) ? (1 << 30) - 1 : 1 - (1 << 30);
        else tile[i] = i == 0 ? (1 << 30) - 1 : 0;
    }
}

static void check_shape(const dhpsf_fft_vec_ops *ops, int m, int n, int r, int kind, int with_ref)
{
    const int nh = n / 2 + 1, w = 2 * r + 1;
    const size_t mn = (size_t)m * n, sn = (size_t)m * nh;
    size_t bytes = dhpsf_fft2_plan_bytes(m, n);
    void *mem = tu_xmalloc(bytes + 64);
    dhpsf_fft2 f;
    int32_t *tile = (int32_t *)tu_xmalloc(sizeof(int32_t) * mn);
    int32_t *back_v = (int32_t *)tu_xmalloc(sizeof(int32_t) * mn);
    int32_t *back_k = (int32_t *)tu_xmalloc(sizeof(int32_t) * mn);
    dhpsf_cpx *rowspec = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * sn);
    dhpsf_cpx *sv = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * sn);
    dhpsf_cpx *sk = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * sn);
    int32_t *L = (int32_t *)tu_xmalloc(sizeof(int32_t) * sn);
    int32_t *cv = (int32_t *)tu_xmalloc(sizeof(int32_t) * (size_t)w * w);
    int32_t *ck = (int32_t *)tu_xmalloc(sizeof(int32_t) * (size_t)w * w);
    dhpsf_cpx *colbuf = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * 2 * (size_t)m);
    dhpsf_cpx *rows = (dhpsf_cpx *)tu_xmalloc(sizeof(dhpsf_cpx) * (size_t)w * nh);
    int32_t *rowout = (int32_t *)tu_xmalloc(sizeof(int32_t) * (size_t)n);
    void *vec;
    tu_rng g;
    size_t i;
    int64_t e_fwd, e_inv, e_sym;
    assert_true(bytes > 0);
    assert_int_equal(dhpsf_fft2_init(&f, m, n, (char *)mem + 16 - (uintptr_t)mem % 16, bytes), 0);
    assert_non_null(f.vec);
    vec = f.vec;
    ops->init(&f, vec);
    f.vops = ops;
    tu_rng_seed(&g, (uint64_t)(m * 7919 + n + kind));
    fill(tile, mn, kind, &g);
    dhpsf_fft2_forward(&f, tile, rowspec, sv);
    f.vec = NULL;
    dhpsf_fft2_forward(&f, tile, rowspec, sk);
    e_fwd = max_abs_diff(&sv[0].r, &sk[0].r, 2 * sn);
    /* the inverse of a spectrum the pipeline would give it: this one ×2^k,
     * the block scaling the Wiener stage applies (peak just below 2^30) */
    {
        int32_t peak = 1;
        int sh = 0;
        for (i = 0; i < sn; i++) {
            int32_t a = sk[i].r < 0 ? -sk[i].r : sk[i].r, b = sk[i].i < 0 ? -sk[i].i : sk[i].i;
            if (a > peak) peak = a;
            if (b > peak) peak = b;
        }
        while (sh < 30 && ((int64_t)peak << (sh + 1)) < ((int64_t)1 << 30)) sh++;
        for (i = 0; i < sn; i++) { sv[i].r = sk[i].r * (1 << sh); sv[i].i = sk[i].i * (1 << sh); }
    }
    dhpsf_fft2_inverse(&f, sv, rowspec, back_k);
    f.vec = vec;
    dhpsf_fft2_inverse(&f, sv, rowspec, back_v);
    e_inv = max_abs_diff(back_v, back_k, mn);
    /* a point-symmetric real spectrum (the pipeline's log power, Q24): |F|'s
     * bits as a stand-in, symmetric because F is Hermitian */
    for (i = 0; i < sn; i++) {
        const int64_t p = (int64_t)sk[i].r * sk[i].r + (int64_t)sk[i].i * sk[i].i;
        L[i] = (int32_t)((p >> 32) & 0x3fffffff) - (1 << 29);
    }
    dhpsf_fft2_inverse_sym_partial(&f, L, r, colbuf, rows, rowout, cv);
    f.vec = NULL;
    dhpsf_fft2_inverse_sym_partial(&f, L, r, colbuf, rows, rowout, ck);
    f.vec = vec;
    e_sym = max_abs_diff(cv, ck, (size_t)w * w);
    print_message("%d lanes %4dx%-4d r=%2d %-10s vector - KissFFT max |diff|: forward %lld  inverse %lld  cepstrum %lld\n",
                  ops->lanes, m, n, r, kind == RANDOM ? "random" : kind == FULL_SCALE ? "full-scale" : "impulse", (long long)e_fwd,
                  (long long)e_inv, (long long)e_sym);
    assert_int_equal(e_fwd, 0);
    assert_int_equal(e_inv, 0);
    assert_int_equal(e_sym, 0);
    if (with_ref) {
        double *re = (double *)tu_xmalloc(sizeof(double) * sn), *im = (double *)tu_xmalloc(sizeof(double) * sn);
        double snr, maxe;
        ref_forward(tile, m, n, re, im);
        ref_error(sk, re, im, sn, &snr, &maxe);
        print_message("%4dx%-4d forward against a double DFT / (m·n): SNR %.1f dB, max |error| %.1f Q31 steps\n", m,
                      n, snr, maxe);
        /* KissFFT's own Q31 accuracy, random data (measured on x86-64 and
         * aarch64, the same bits: 32x32 143.7 dB / 3.1 steps, 64x128
         * 134.2 dB / 3.6, 256x256 125.1 dB / 4.4); CMSIS-DSP's q31 class
         * is ~90 dB */
        assert_true(snr > 115.0);
        assert_true(maxe <= 6.0);
        free(re);
        free(im);
    }
    free(mem); free(tile); free(back_v); free(back_k); free(rowspec); free(sv); free(sk); free(L);
    free(cv); free(ck); free(colbuf); free(rows); free(rowout);
}

static void test_bit_exact(void **state)
{
    static const int shapes[][3] = {
        { 4, 4, 1 }, { 8, 16, 3 }, { 16, 8, 3 }, { 32, 32, 5 }, { 64, 32, 7 }, { 32, 64, 7 }, { 128, 128, 20 },
        { 256, 256, 22 }, { 256, 64, 13 }, { 512, 128, 40 }, { 1024, 32, 9 }, { 32, 1024, 9 },
    };
    const dhpsf_fft_vec_ops *ops;
    size_t s;
    int kind, i;
    (void)state;
    /* every variant this CPU runs, on the shapes its lanes divide */
    for (i = 0; (ops = dhpsf_fft2_vec_variant(i)) != NULL; i++)
        for (s = 0; s < sizeof shapes / sizeof shapes[0]; s++)
            if (shapes[s][0] % ops->lanes == 0 && shapes[s][1] % ops->lanes == 0)
                for (kind = RANDOM; kind <= IMPULSE; kind++)
                    check_shape(ops, shapes[s][0], shapes[s][1], shapes[s][2], kind, 0);
    assert_true(i >= 1);
}

static void test_accuracy(void **state)
{
    const dhpsf_fft_vec_ops *ops = dhpsf_fft2_vec_variant(0);
    (void)state;
    assert_non_null(ops);
    check_shape(ops, 32, 32, 5, RANDOM, 1);
    check_shape(ops, 64, 128, 7, RANDOM, 1);
    check_shape(ops, 256, 256, 22, RANDOM, 1);
}
#else
static void test_bit_exact(void **state)
{
    (void)state;
#if DHPSF_FIXED
    assert_null(dhpsf_fft2_vec_variant(0));
    print_message("fixed build without vector transforms on this target: KissFFT only\n");
#else
    assert_false(tu_fixed());
    print_message("float build: its vector transforms are test_fft_vec's\n");
#endif
}

static void test_accuracy(void **state) { (void)state; }
#endif

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bit_exact),
        cmocka_unit_test(test_accuracy),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
