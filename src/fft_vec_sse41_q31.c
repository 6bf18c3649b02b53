/* The fixed build's vectorised transforms on x86-64: the primitives of
 * fft_vec_q31_tmpl.h (which holds the method), 4 lanes of int32, with
 * SSE4.1's PMULDQ (signed 32×32→64, even lanes; the odd ones shifted down
 * first). Only the functions of this file are built for SSE4.1 and fft.c
 * picks them only where the CPU has it (KissFFT otherwise): SSE2 alone has
 * no signed widening multiply, and the transform built from unsigned ones
 * costs more instructions than KissFFT's scalar code (measured). The results
 * are KissFFT's bit for bit like the NEON build's. */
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
#pragma clang attribute push(__attribute__((target("sse4.1"))), apply_to = function)
#else
#pragma GCC target("sse4.1")
#endif
#define V 4
#define VEC(name) name##_q31
typedef int32_t vi __attribute__((vector_size(V * sizeof(int32_t))));
#define ALWAYS static inline __attribute__((always_inline))

/* sround of the 64-bit sums of the even lanes (e) and of the odd ones (o),
 * repacked: (x + 2^30) >> 31 truncated to 32 bits is bits 31..62, which a
 * logical shift gives as well as an arithmetic one */
ALWAYS vi q_pack(__m128i e, __m128i o)
{
    const __m128i half = _mm_set1_epi64x((int64_t)1 << 30);
    e = _mm_srli_epi64(_mm_add_epi64(e, half), 31);
    o = _mm_slli_epi64(_mm_add_epi64(o, half), 1);
    return (vi)_mm_blend_epi16(e, o, 0xcc);
}

ALWAYS vi q_mulc(vi x, int32_t c)
{
    const __m128i a = (__m128i)x, k = _mm_set1_epi32(c);
    return q_pack(_mm_mul_epi32(a, k), _mm_mul_epi32(_mm_srli_epi64(a, 32), k));
}

ALWAYS void q_cmul(vi ar, vi ai, int32_t wr, int32_t wi, vi *pr, vi *pi)
{
    const __m128i a0 = (__m128i)ar, b0 = (__m128i)ai, a1 = _mm_srli_epi64(a0, 32), b1 = _mm_srli_epi64(b0, 32);
    const __m128i kr = _mm_set1_epi32(wr), ki = _mm_set1_epi32(wi);
    *pr = q_pack(_mm_sub_epi64(_mm_mul_epi32(a0, kr), _mm_mul_epi32(b0, ki)),
                 _mm_sub_epi64(_mm_mul_epi32(a1, kr), _mm_mul_epi32(b1, ki)));
    *pi = q_pack(_mm_add_epi64(_mm_mul_epi32(a0, ki), _mm_mul_epi32(b0, kr)),
                 _mm_add_epi64(_mm_mul_epi32(a1, ki), _mm_mul_epi32(b1, kr)));
}

/* floor((a ± b) / 2) without a 33-bit sum */
ALWAYS vi q_hsum(vi a, vi b) { return (a >> 1) + (b >> 1) + (a & b & 1); }
ALWAYS vi q_hdiff(vi a, vi b) { return (a >> 1) - (b >> 1) - (~a & b & 1); }

#include "fft_vec_q31_tmpl.h"
#if defined(__clang__)
#pragma clang attribute pop
#endif
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_gen_unused;
#endif
