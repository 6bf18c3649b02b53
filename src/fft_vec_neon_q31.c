/* The fixed build's vectorised transforms on aarch64 NEON: the primitives
 * of fft_vec_q31_tmpl.h (which holds the method), 4 lanes of int32.
 *  - sround(x·c) is SQRDMULH exactly: (2xc + 2^31) >> 32 = (xc + 2^30) >> 31,
 *    saturating only for INT32_MIN², which no constant here is;
 *  - KissFFT's C_MUL rounds the sum of two 64-bit products once, which
 *    SQRDMULH per product would not reproduce: SMULL/SMLSL into 64 bits,
 *    then RSHRN #31 (rounding narrow, truncating like sround's cast);
 *  - SHADD/SHSUB are fft.c's HALF_SUM / HALF_DIFF (sums in 33 bits). */
#include <stdint.h>
#include <string.h>
#include "kiss_config.h"
#include "kiss_fft.h"
#include "_kiss_fft_guts.h"
#include "fft.h"
#include "kiss_plan.h"

#if DHPSF_FFT_VEC_Q31 && defined(__aarch64__)
#include <arm_neon.h>
#define V 4
#define VEC(name) name##_q31
typedef int32x4_t vi;

static inline __attribute__((always_inline)) vi q_mulc(vi x, int32_t c) { return vqrdmulhq_n_s32(x, c); }

static inline __attribute__((always_inline)) void q_cmul(vi ar, vi ai, int32_t wr, int32_t wi, vi *pr, vi *pi)
{
    int64x2_t rl = vmull_n_s32(vget_low_s32(ar), wr), rh = vmull_high_n_s32(ar, wr);
    int64x2_t il = vmull_n_s32(vget_low_s32(ar), wi), ih = vmull_high_n_s32(ar, wi);
    rl = vmlsl_n_s32(rl, vget_low_s32(ai), wi);
    rh = vmlsl_high_n_s32(rh, ai, wi);
    il = vmlal_n_s32(il, vget_low_s32(ai), wr);
    ih = vmlal_high_n_s32(ih, ai, wr);
    *pr = vrshrn_high_n_s64(vrshrn_n_s64(rl, 31), rh, 31);
    *pi = vrshrn_high_n_s64(vrshrn_n_s64(il, 31), ih, 31);
}

static inline __attribute__((always_inline)) vi q_hsum(vi a, vi b) { return vhaddq_s32(a, b); }
static inline __attribute__((always_inline)) vi q_hdiff(vi a, vi b) { return vhsubq_s32(a, b); }

#include "fft_vec_q31_tmpl.h"
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_neon_unused;
#endif
