/* The fixed build's Wiener gain (wiener.c; the separable transfer: wiener_f32.c).
 * θ Q16 degrees, p Q16 px. Phases are binary angles, so the per-index
 * increments of the lobe-pair transfer wrap for free; cos/sin by CORDIC,
 * Q30. The gain divides by a Newton reciprocal (fixmath.c), not by a 64-bit
 * division per sample. Ĥ0 factors Q30, 1/SNR Q30, the real gain Q22 (kept in s.logp,
 * free at this point), the filtered spectrum block-scaled so its peak is
 * just below 2^30: spec2 = gain · spec · 2^wiener_exp. */
#include "internal.h"

/* The Wiener gain in NEON lanes on aarch64 (gain4), the same values as the
 * scalar gain_bin bit for bit: the golden vectors hold both. */
#if defined(__aarch64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(DHPSF_NO_VEC)
#include <arm_neon.h>
#define WIENER_NEON 1
#else
#define WIENER_NEON 0
#endif
/* and in AVX2 lanes on x86-64 CPUs with it (column_avx2; fft.h's
 * DHPSF_AVX_SPLIT checks the CPU), bit for bit likewise */
#if defined(__x86_64__) && DHPSF_AVX_SPLIT && !defined(DHPSF_NO_VEC)
#include <immintrin.h>
#define WIENER_AVX2 1
#else
#define WIENER_AVX2 0
#endif

/* Σ log2 |z|² per ring, Q24, bin by bin (no scratch needed) */
void dhpsf_ring_log_sums(const dhpsf_cpx *spec, const unsigned char *ring, int total, int32_t *scratch, int64_t *sl)
{
    int i;
    (void)scratch;
    for (i = 0; i < total; i++) sl[ring[i]] += dhpsf_log2_q24(s_power(spec[i]));
}

/* N/P = 2^-d, Q30, for d = log2(P/N) in Q24 */
int64_t dhpsf_ratio_of(int64_t d)
{
    return dhpsf_exp2_neg_q30(d >= ((int64_t)1 << 32) ? 0xffffffffu : (uint32_t)(d >> 8));
}

/* 1/SNR = Ĥ0²·r/(2(1 − r)) plus the model's floor, Q20 */
int32_t dhpsf_ring_isnr(int32_t g2, int64_t r)
{
    const int64_t isr = (((((int64_t)g2 * r) >> 30) << 20) / (2 * (((int64_t)1 << 30) - r))) + DHPSF_MODEL_FLOOR_Q20;
    return (int32_t)(isr < (int64_t)DHPSF_ISNR_MAX_Q20 ? isr : (int64_t)DHPSF_ISNR_MAX_Q20);
}

void dhpsf_wiener_phases(dhpsf_ctx *ctx, int32_t theta_q16, int32_t p_q16)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    int lm = 0, ln = 0, k, c;
    int32_t ct, st;
    uint32_t da, db, bam;
    while ((1 << lm) < m) lm++;
    while ((1 << ln) < ctx->n) ln++;
    if (theta_q16 < 0) theta_q16 += 180 << 16;
    bam = (uint32_t)((((uint64_t)(uint32_t)theta_q16) << 16) / 360u);
    dhpsf_sincos_q30(bam, &ct, &st);
    /* phase per index in turns·2^32: p·sinθ/m and p·cosθ/n */
    da = (uint32_t)(((int64_t)p_q16 * st) / ((int64_t)1 << (14 + lm)));
    db = (uint32_t)(((int64_t)p_q16 * ct) / ((int64_t)1 << (14 + ln)));
    for (k = 0; k < m; k++) {
        int ks = k < m / 2 ? k : k - m;
        dhpsf_sincos_q30((uint32_t)ks * da, &s->cos_a[k], &s->sin_a[k]);
    }
    for (c = 0; c < nh; c++) dhpsf_sincos_q30((uint32_t)c * db, &s->cos_b[c], &s->sin_b[c]);
    s->gain_peak = 0;
}

/* g = h·2^22 / den, by the reciprocal (den <= 2^31: h² <= 2^60, 1/SNR <=
 * 2^30), truncated towards zero like the division, saturated to int32 */
static inline int32_t gain_of(int64_t h, int64_t den)
{
    int64_t g;
    int dsh = 0, kr;
    uint64_t y, ah = (uint64_t)(h < 0 ? -h : h);
    /* a closed ring's 1/SNR (up to 2^40) exceeds the reciprocal's range:
     * scale den and h down together */
    while (den > 0x7fffffffLL) { den >>= 1; dsh++; }
    ah >>= dsh;
    y = dhpsf_recip_q30((uint32_t)den, &kr);
    g = (int64_t)((ah * y) >> (40 - kr));
    if (h < 0) g = -g;
    return dhpsf_sat32(g);
}

/* One bin: its gain into f, the filtered sample's magnitude bound into the peak. */
static inline void gain_bin(const dhpsf_ctx *ctx, int c, int k, int64_t cb, int64_t sb, int64_t gn,
                            const dhpsf_cpx *in, int32_t *f, uint64_t *peak)
{
    const dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m;
    const int64_t d = (s->cos_a[k] * cb - s->sin_a[k] * sb) >> 30;
    const int64_t h = (((gn * ctx->g_m[k]) >> 30) * d) >> 30;
    const int64_t den = ((h * h) >> 30) +
                        (ctx->inv_snr ? ctx->inv_snr : (int64_t)s->ring_isnr[ctx->ring_of[(size_t)c * m + k]] << 10);
    const int64_t pr = (int64_t)in[k].r * (f[k] = gain_of(h, den)), pi = (int64_t)in[k].i * f[k];
    const uint64_t a = (uint64_t)(pr < 0 ? -pr : pr) | (uint64_t)(pi < 0 ? -pi : pi);
    if (a > *peak) *peak = a;
}

#if WIENER_NEON
/* Four bins of gain_bin in NEON lanes, the same integer steps: every
 * intermediate gain_bin keeps in 64 bits but that fits 32 here (|cos|,
 * |sin|, Ĥ0 <= 2^30 + CORDIC's few units, so d and h < 2^31; the
 * reciprocal's y <= 2^31) is narrowed, the rest stays in 64-bit lanes. */
static inline void gain4(const dhpsf_ctx *ctx, int c, int k, int32_t cos_b, int32_t sin_b, int32_t g_n,
                        const dhpsf_cpx *in, int32_t *f, uint64x2_t *pk)
{
    const dhpsf_scratch *s = &ctx->s;
    const int32x4_t ca = vld1q_s32(&s->cos_a[k]), sa = vld1q_s32(&s->sin_a[k]), gm = vld1q_s32(&ctx->g_m[k]);
    const int32x4_t d = vcombine_s32(vshrn_n_s64(vmlsl_n_s32(vmull_n_s32(vget_low_s32(ca), cos_b), vget_low_s32(sa), sin_b), 30),
                                     vshrn_n_s64(vmlsl_high_n_s32(vmull_high_n_s32(ca, cos_b), sa, sin_b), 30));
    const int32x4_t gmn = vcombine_s32(vshrn_n_s64(vmull_n_s32(vget_low_s32(gm), g_n), 30),
                                       vshrn_n_s64(vmull_high_n_s32(gm, g_n), 30));
    const int32x4_t h = vcombine_s32(vshrn_n_s64(vmull_s32(vget_low_s32(gmn), vget_low_s32(d)), 30),
                                     vshrn_n_s64(vmull_high_s32(gmn, d), 30));
    int64x2_t il, ih, dl, dh;
    uint32x4_t den, x, y, ah, gs, neg;
    int32x4_t sh, fv;
    int32x4x2_t z;
    uint64x2_t al, ahh;
    uint32_t lane[4];
    int i;
    if (ctx->inv_snr) {
        il = ih = vdupq_n_s64(ctx->inv_snr);
    } else {
        int64_t t[4];
        for (i = 0; i < 4; i++) t[i] = (int64_t)s->ring_isnr[ctx->ring_of[(size_t)c * ctx->m + k + i]] << 10;
        il = vld1q_s64(t);
        ih = vld1q_s64(t + 2);
    }
    dl = vaddq_s64(vshrq_n_s64(vmull_s32(vget_low_s32(h), vget_low_s32(h)), 30), il);
    dh = vaddq_s64(vshrq_n_s64(vmull_high_s32(h, h), 30), ih);
    /* gain_of's halving of den (and |h|) until den <= 2^31 − 1, as one
     * shift: by the bit length of den >> 31 (den < 2^42) */
    {
        const uint32x4_t hi = vcombine_u32(vmovn_u64(vshrq_n_u64(vreinterpretq_u64_s64(dl), 31)),
                                           vmovn_u64(vshrq_n_u64(vreinterpretq_u64_s64(dh), 31)));
        const int32x4_t rsh = vsubq_s32(vreinterpretq_s32_u32(vclzq_u32(hi)), vdupq_n_s32(32));   /* −dsh */
        den = vcombine_u32(vmovn_u64(vshlq_u64(vreinterpretq_u64_s64(dl), vmovl_s32(vget_low_s32(rsh)))),
                           vmovn_u64(vshlq_u64(vreinterpretq_u64_s64(dh), vmovl_high_s32(rsh))));
        ah = vshlq_u32(vreinterpretq_u32_s32(vabsq_s32(h)), rsh);
    }
    /* dhpsf_recip_q30, four at once (the seed a gather) */
    sh = vreinterpretq_s32_u32(vclzq_u32(den));
    x = vshlq_u32(den, sh);
    vst1q_u32(lane, vshrq_n_u32(x, 24));
    for (i = 0; i < 4; i++) lane[i] = (1u << 30) + ((uint32_t)dhpsf_recip_seed[lane[i] & 127] << 15);
    y = vld1q_u32(lane);
    for (i = 0; i < 2; i++) {
        const uint32x4_t xy = vcombine_u32(vshrn_n_u64(vmull_u32(vget_low_u32(x), vget_low_u32(y)), 32),
                                           vshrn_n_u64(vmull_high_u32(x, y), 32));
        const uint32x4_t t = vsubq_u32(vdupq_n_u32(2u << 30), xy);
        y = vcombine_u32(vshrn_n_u64(vmull_u32(vget_low_u32(y), vget_low_u32(t)), 30),
                         vshrn_n_u64(vmull_high_u32(y, t), 30));
    }
    /* g = (|h|·y) >> (40 − sh), saturated to int32 with h's sign */
    {
        const int32x4_t rs = vsubq_s32(sh, vdupq_n_s32(40));   /* negative: a right shift */
        const uint64x2_t gl = vshlq_u64(vmull_u32(vget_low_u32(ah), vget_low_u32(y)), vmovl_s32(vget_low_s32(rs)));
        const uint64x2_t gh = vshlq_u64(vmull_high_u32(ah, y), vmovl_high_s32(rs));
        neg = vreinterpretq_u32_s32(vshrq_n_s32(h, 31));
        gs = vminq_u32(vcombine_u32(vqmovn_u64(gl), vqmovn_u64(gh)), vsubq_u32(vdupq_n_u32(0x7fffffffu), neg));
        fv = vreinterpretq_s32_u32(vsubq_u32(veorq_u32(gs, neg), neg));
    }
    vst1q_s32(&f[k], fv);
    z = vld2q_s32(&in[k].r);
    al = vorrq_u64(vreinterpretq_u64_s64(vabsq_s64(vmull_s32(vget_low_s32(z.val[0]), vget_low_s32(fv)))),
                   vreinterpretq_u64_s64(vabsq_s64(vmull_s32(vget_low_s32(z.val[1]), vget_low_s32(fv)))));
    ahh = vorrq_u64(vreinterpretq_u64_s64(vabsq_s64(vmull_high_s32(z.val[0], fv))),
                    vreinterpretq_u64_s64(vabsq_s64(vmull_high_s32(z.val[1], fv))));
    pk[0] = vbslq_u64(vcgtq_u64(al, pk[0]), al, pk[0]);
    pk[1] = vbslq_u64(vcgtq_u64(ahh, pk[1]), ahh, pk[1]);
}
#endif

#if WIENER_AVX2
/* gain_bin for bins 0 .. m4−1 of column c, four at a time in 64-bit AVX2
 * lanes, the same integer steps (see gain4): the 32×32 products by VPMULDQ /
 * VPMULUDQ on each lane's low half; right shifts logical where the value is
 * non-negative or only its low 32 bits are used after; the two bit lengths
 * (the closed rings' halving, the reciprocal's CLZ) by an integer binary
 * search (no floating point, as everywhere in this build); the seed pair
 * gathered from the 16-bit table by its even index (no read past it). */
__attribute__((target("avx2"))) static inline __m256i bitlen_avx2(__m256i v, int top)
{
    /* the bit length of each 64-bit lane v < 2^(2·top): top = 16 or 8 */
    __m256i n = _mm256_setzero_si256();
    int b;
    for (b = top; b >= 1; b /= 2) {
        const __m256i step = _mm256_and_si256(_mm256_cmpgt_epi64(v, _mm256_set1_epi64x(((int64_t)1 << b) - 1)),
                                              _mm256_set1_epi64x(b));
        v = _mm256_srlv_epi64(v, step);
        n = _mm256_add_epi64(n, step);
    }
    return _mm256_add_epi64(n, v);   /* v is 0 or 1 now */
}

__attribute__((target("avx2"))) static void column_avx2(const dhpsf_ctx *ctx, int c, int32_t cos_b, int32_t sin_b,
                                                        int32_t g_n, const dhpsf_cpx *in, int32_t *f, int m4,
                                                        uint64_t *peak_io)
{
    const dhpsf_scratch *s = &ctx->s;
    const __m256i cb = _mm256_set1_epi64x(cos_b), sb = _mm256_set1_epi64x(sin_b), gn = _mm256_set1_epi64x(g_n);
    const __m256i zero = _mm256_setzero_si256();
    const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6);
    __m256i pk = zero;
    uint64_t l[4];
    int k, i;
    for (k = 0; k < m4; k += 4) {
        const __m256i ca = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)(const void *)&s->cos_a[k]));
        const __m256i sa = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)(const void *)&s->sin_a[k]));
        const __m256i gm = _mm256_cvtepi32_epi64(_mm_loadu_si128((const __m128i *)(const void *)&ctx->g_m[k]));
        const __m256i d = _mm256_srli_epi64(_mm256_sub_epi64(_mm256_mul_epi32(ca, cb), _mm256_mul_epi32(sa, sb)), 30);
        const __m256i gmn = _mm256_srli_epi64(_mm256_mul_epi32(gn, gm), 30);
        const __m256i h = _mm256_srli_epi64(_mm256_mul_epi32(gmn, d), 30);        /* h in the low halves */
        const __m256i neg = _mm256_cmpgt_epi64(zero, _mm256_slli_epi64(h, 32));   /* h < 0 */
        __m256i isnr, den, dsh, ah, sh, x, y, g, gs, fv, v, pr, pi, a;
        __m128i idx32, pair;
        if (ctx->inv_snr) {
            isnr = _mm256_set1_epi64x(ctx->inv_snr);
        } else {
            const unsigned char *ro = ctx->ring_of + (size_t)c * ctx->m + k;
            isnr = _mm256_setr_epi64x((int64_t)s->ring_isnr[ro[0]] << 10, (int64_t)s->ring_isnr[ro[1]] << 10,
                                      (int64_t)s->ring_isnr[ro[2]] << 10, (int64_t)s->ring_isnr[ro[3]] << 10);
        }
        den = _mm256_add_epi64(_mm256_srli_epi64(_mm256_mul_epi32(h, h), 30), isnr);
        /* dsh = bit length of den >> 31 (< 2^11) */
        dsh = bitlen_avx2(_mm256_srli_epi64(den, 31), 8);
        den = _mm256_srlv_epi64(den, dsh);
        ah = _mm256_srlv_epi64(_mm256_and_si256(_mm256_abs_epi32(h), _mm256_set1_epi64x(0xffffffffLL)), dsh);
        /* sh = CLZ32(den) = 32 − its bit length, den in [1, 2^31) */
        sh = _mm256_sub_epi64(_mm256_set1_epi64x(32), bitlen_avx2(den, 16));
        x = _mm256_sllv_epi64(den, sh);
        idx32 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
                    _mm256_and_si256(_mm256_srli_epi64(x, 24), _mm256_set1_epi64x(127)), even));
        pair = _mm_i32gather_epi32((const int *)(const void *)dhpsf_recip_seed,
                                   _mm_andnot_si128(_mm_set1_epi32(1), idx32), 2);
        pair = _mm_and_si128(_mm_srlv_epi32(pair, _mm_slli_epi32(_mm_and_si128(idx32, _mm_set1_epi32(1)), 4)),
                             _mm_set1_epi32(0xffff));
        y = _mm256_add_epi64(_mm256_set1_epi64x((int64_t)1 << 30), _mm256_slli_epi64(_mm256_cvtepu32_epi64(pair), 15));
        for (i = 0; i < 2; i++) {
            const __m256i xy = _mm256_srli_epi64(_mm256_mul_epu32(x, y), 32);
            y = _mm256_srli_epi64(_mm256_mul_epu32(y, _mm256_sub_epi64(_mm256_set1_epi64x((int64_t)2 << 30), xy)), 30);
        }
        g = _mm256_srlv_epi64(_mm256_mul_epu32(ah, y), _mm256_sub_epi64(_mm256_set1_epi64x(40), sh));
        {
            const __m256i lim = _mm256_sub_epi64(_mm256_set1_epi64x(0x7fffffffLL), neg);
            gs = _mm256_blendv_epi8(g, lim, _mm256_cmpgt_epi64(g, lim));
        }
        fv = _mm256_sub_epi64(_mm256_xor_si256(gs, neg), neg);
        _mm_storeu_si128((__m128i *)(void *)&f[k], _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(fv, even)));
        v = _mm256_loadu_si256((const __m256i *)(const void *)&in[k]);
        pr = _mm256_mul_epi32(v, fv);
        pi = _mm256_mul_epi32(_mm256_srli_epi64(v, 32), fv);
        {
            const __m256i sr = _mm256_cmpgt_epi64(zero, pr), si = _mm256_cmpgt_epi64(zero, pi);
            a = _mm256_or_si256(_mm256_sub_epi64(_mm256_xor_si256(pr, sr), sr),
                                _mm256_sub_epi64(_mm256_xor_si256(pi, si), si));
        }
        pk = _mm256_blendv_epi8(pk, a, _mm256_cmpgt_epi64(a, pk));
    }
    _mm256_storeu_si256((__m256i *)(void *)l, pk);
    for (i = 0; i < 4; i++)
        if (l[i] > *peak_io) *peak_io = l[i];
}
#endif

/* The gains of column c into s.logp (Q22), tracking the filtered spectrum's peak. */
void dhpsf_wiener_column(dhpsf_ctx *ctx, int c, int32_t cos_b, int32_t sin_b, int32_t g_n)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m;
    const dhpsf_cpx *in = s->spec + (size_t)c * m;
    int32_t *f = s->logp + (size_t)c * m;
    uint64_t peak = s->gain_peak;
    int k = 0;
#if WIENER_NEON
    {
        uint64x2_t pk[2] = { vdupq_n_u64(0), vdupq_n_u64(0) };
        uint64_t l[2];
        for (; k + 4 <= m; k += 4) gain4(ctx, c, k, cos_b, sin_b, g_n, in, f, pk);
        pk[0] = vbslq_u64(vcgtq_u64(pk[1], pk[0]), pk[1], pk[0]);
        vst1q_u64(l, pk[0]);
        if (l[0] > peak) peak = l[0];
        if (l[1] > peak) peak = l[1];
    }
#endif
#if WIENER_AVX2
    if (dhpsf_cpu_avx()) {
        column_avx2(ctx, c, cos_b, sin_b, g_n, in, f, m & ~3, &peak);
        k = m & ~3;
    }
#endif
    for (; k < m; k++) gain_bin(ctx, c, k, cos_b, sin_b, g_n, in, f, &peak);
    s->gain_peak = peak;
}

void dhpsf_wiener_column_scalar(dhpsf_ctx *ctx, int c, int32_t cos_b, int32_t sin_b, int32_t g_n)
{
    dhpsf_scratch *s = &ctx->s;
    const dhpsf_cpx *in = s->spec + (size_t)c * ctx->m;
    int32_t *f = s->logp + (size_t)c * ctx->m;
    uint64_t peak = s->gain_peak;
    int k;
    for (k = 0; k < ctx->m; k++) gain_bin(ctx, c, k, cos_b, sin_b, g_n, in, f, &peak);
    s->gain_peak = peak;
}

/* The filtered spectrum block-scaled so its peak is just below 2^30.
 * (AVX2 besides on x86-64, DHPSF_AVX_SPLIT.) */
DHPSF_BODY void wiener_finish_body(dhpsf_ctx *ctx)
{
    dhpsf_scratch *s = &ctx->s;
    const int m = ctx->m, nh = ctx->nh;
    const uint64_t peak = s->gain_peak;
    int k, c, sh;
    sh = peak ? 64 - dhpsf_clz64(peak) - 30 : 0;
    if (sh < -8) sh = -8;
    s->wiener_exp = 22 - sh;
    for (c = 0; c < nh; c++) {
        const dhpsf_cpx *in = s->spec + (size_t)c * m;
        const int32_t *f = s->logp + (size_t)c * m;
        dhpsf_cpx *o = s->spec2 + (size_t)c * m;
        k = 0;
#if WIENER_NEON
        {
            /* SRSHL by −sh is shr_round's (v + 2^(sh−1)) >> sh (and its
             * left shift for sh <= 0), SQXTN its sat32 */
            const int64x2_t rs = vdupq_n_s64(-sh);
            for (; k + 4 <= m; k += 4) {
                const int32x4x2_t z = vld2q_s32(&in[k].r);
                const int32x4_t g = vld1q_s32(&f[k]);
                int32x4x2_t y;
                y.val[0] = vcombine_s32(vqmovn_s64(vrshlq_s64(vmull_s32(vget_low_s32(z.val[0]), vget_low_s32(g)), rs)),
                                        vqmovn_s64(vrshlq_s64(vmull_high_s32(z.val[0], g), rs)));
                y.val[1] = vcombine_s32(vqmovn_s64(vrshlq_s64(vmull_s32(vget_low_s32(z.val[1]), vget_low_s32(g)), rs)),
                                        vqmovn_s64(vrshlq_s64(vmull_high_s32(z.val[1], g), rs)));
                vst2q_s32(&o[k].r, y);
            }
        }
#endif
        for (; k < m; k++) {
            o[k].r = dhpsf_sat32(dhpsf_shr_round((int64_t)in[k].r * f[k], sh));
            o[k].i = dhpsf_sat32(dhpsf_shr_round((int64_t)in[k].i * f[k], sh));
        }
    }
}

DHPSF_AVX_ENTRY_VOID(dhpsf_wiener_finish, wiener_finish_body, (dhpsf_ctx *ctx), (ctx))
