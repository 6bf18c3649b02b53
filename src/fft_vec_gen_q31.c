/* The fixed build's vectorised transforms without NEON: the primitives of
 * fft_vec_q31_tmpl.h (which holds the method) in GCC vector arithmetic,
 * 4 lanes of int32, the products widened to 64-bit lanes. The compiler picks
 * the instructions (SSE2 on x86-64); the results are KissFFT's bit for bit
 * like the NEON build's. */
#include <stdint.h>
#include <string.h>
#include "kiss_config.h"
#include "kiss_fft.h"
#include "_kiss_fft_guts.h"
#include "fft.h"
#include "kiss_plan.h"

#if DHPSF_FFT_VEC_Q31 && !defined(__aarch64__)
#if defined(__x86_64__)
/* SSE4.1's PMULDQ is the signed 32×32→64 multiply; without it (SSE2) the
 * compiler builds each from unsigned ones and the transform costs more
 * than KissFFT's scalar one. fft.c uses this variant only where the CPU has
 * SSE4.1. */
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("sse4.1"))), apply_to = function)
#else
#pragma GCC target("sse4.1")
#endif
#endif
#define V 4
#define VEC(name) name##_q31
typedef int32_t vi __attribute__((vector_size(V * sizeof(int32_t))));
typedef int64_t vl __attribute__((vector_size(V * sizeof(int64_t))));

/* sround of 64-bit lanes, truncated to 32 bits as its cast does (a macro:
 * a 32-byte vector argument would change the calling convention) */
#define Q_ROUND(p) __builtin_convertvector(((p) + ((int64_t)1 << 30)) >> 31, vi)

static inline __attribute__((always_inline)) vi q_mulc(vi x, int32_t c)
{
    return Q_ROUND(__builtin_convertvector(x, vl) * (int64_t)c);
}

static inline __attribute__((always_inline)) void q_cmul(vi ar, vi ai, int32_t wr, int32_t wi, vi *pr, vi *pi)
{
    const vl a = __builtin_convertvector(ar, vl), b = __builtin_convertvector(ai, vl);
    *pr = Q_ROUND(a * (int64_t)wr - b * (int64_t)wi);
    *pi = Q_ROUND(a * (int64_t)wi + b * (int64_t)wr);
}

static inline __attribute__((always_inline)) vi q_hsum(vi a, vi b) { return (a >> 1) + (b >> 1) + (a & b & 1); }
static inline __attribute__((always_inline)) vi q_hdiff(vi a, vi b) { return (a >> 1) - (b >> 1) - (~a & b & 1); }

#include "fft_vec_q31_tmpl.h"
#if defined(__x86_64__) && defined(__clang__)
#pragma clang attribute pop
#endif
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_gen_unused;
#endif
