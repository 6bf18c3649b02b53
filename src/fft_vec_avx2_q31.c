/* The fixed build's vectorised transforms on x86-64 CPUs with AVX2: the
 * primitives of fft_vec_q31_tmpl.h (which holds the method), 8 lanes of
 * int32, VPMULDQ as fft_vec_sse41_q31.c uses PMULDQ. Only the functions of
 * this file are built for AVX2; fft.c picks them where the CPU has it and
 * the tile is at least 8×8. KissFFT's bits like the other variants. */
#include <stdint.h>
#include <string.h>
#include "kiss_config.h"
#include "kiss_fft.h"
#include "_kiss_fft_guts.h"
#include "fft.h"
#include "kiss_plan.h"

#if DHPSF_FFT_VEC_Q31 && defined(__x86_64__)
#include <immintrin.h>
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2"))), apply_to = function)
#else
#pragma GCC target("avx2")
#endif
#define V 8
#define VEC(name) name##_q31_v8
typedef int32_t vi __attribute__((vector_size(V * sizeof(int32_t))));
#define ALWAYS static inline __attribute__((always_inline))

/* sround of the even lanes' 64-bit sums (e) and the odd ones' (o), repacked
 * (bits 31..62 of each, see fft_vec_sse41_q31.c) */
ALWAYS vi q_pack(__m256i e, __m256i o)
{
    const __m256i half = _mm256_set1_epi64x((int64_t)1 << 30);
    e = _mm256_srli_epi64(_mm256_add_epi64(e, half), 31);
    o = _mm256_slli_epi64(_mm256_add_epi64(o, half), 1);
    return (vi)_mm256_blend_epi32(e, o, 0xaa);
}

ALWAYS vi q_mulc(vi x, int32_t c)
{
    const __m256i a = (__m256i)x, k = _mm256_set1_epi32(c);
    return q_pack(_mm256_mul_epi32(a, k), _mm256_mul_epi32(_mm256_srli_epi64(a, 32), k));
}

ALWAYS void q_cmul(vi ar, vi ai, int32_t wr, int32_t wi, vi *pr, vi *pi)
{
    const __m256i a0 = (__m256i)ar, b0 = (__m256i)ai, a1 = _mm256_srli_epi64(a0, 32), b1 = _mm256_srli_epi64(b0, 32);
    const __m256i kr = _mm256_set1_epi32(wr), ki = _mm256_set1_epi32(wi);
    *pr = q_pack(_mm256_sub_epi64(_mm256_mul_epi32(a0, kr), _mm256_mul_epi32(b0, ki)),
                 _mm256_sub_epi64(_mm256_mul_epi32(a1, kr), _mm256_mul_epi32(b1, ki)));
    *pi = q_pack(_mm256_add_epi64(_mm256_mul_epi32(a0, ki), _mm256_mul_epi32(b0, kr)),
                 _mm256_add_epi64(_mm256_mul_epi32(a1, ki), _mm256_mul_epi32(b1, kr)));
}

ALWAYS vi q_hsum(vi a, vi b) { return (a >> 1) + (b >> 1) + (a & b & 1); }
ALWAYS vi q_hdiff(vi a, vi b) { return (a >> 1) - (b >> 1) - (~a & b & 1); }

#include "fft_vec_q31_tmpl.h"
#if defined(__clang__)
#pragma clang attribute pop
#endif
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_avx2_unused;
#endif
