/* Vectorised 2-D real transforms of the float build (fft.h). V transforms
 * run side by side, one per lane of a GCC/Clang vector (SSE2 or AVX on
 * x86-64, NEON on ARM), the way KissFFT's USE_SIMD mode interleaves four:
 *  - rows: two real rows share one complex FFT (row a in the real part, row
 *    b in the imaginary part), V pairs per vector, then the spectra are split
 *    by Hermitian symmetry;
 *  - columns: V columns of the half spectrum per vector.
 * The complex FFT is radix-4 Stockham (self-sorting, no bit reversal), its
 * twiddles one table of e^(−2πi t/L) per length. The body is in
 * fft_vec_tmpl.h, compiled here with 4 lanes (SSE2, NEON) and in
 * fft_vec_avx_f32.c with 8 (AVX, x86-64, used when the CPU has it). Every buffer lives in the
 * plan memory the workspace gives (one plan per worker), nothing allocates.
 * Scaling is KissFFT's: unnormalised in both directions. Without vector
 * support (another compiler or target) the float build uses KissFFT only. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "fft.h"

#if DHPSF_FFT_VEC
#define V 4
#define VEC(name) name##_v4
#include "fft_vec_tmpl.h"

const dhpsf_fft_vec_ops *dhpsf_fft2_vec_variant(int i)
{
    if (i == 0) return &dhpsf_fft_vec_v4;
#if DHPSF_FFT_AVX
    __builtin_cpu_init();
    if (i == 1 && __builtin_cpu_supports("avx")) return &dhpsf_fft_vec_v8;
#endif
    return NULL;
}

/* The widest variant this CPU runs. */
static const dhpsf_fft_vec_ops *best(void)
{
    return dhpsf_fft2_vec_variant(1) ? dhpsf_fft2_vec_variant(1) : dhpsf_fft2_vec_variant(0);
}

size_t dhpsf_fft2_vec_bytes(int m, int n)
{
    size_t a = dhpsf_fft_vec_v4.bytes(m, n);
#if DHPSF_FFT_AVX
    size_t b = dhpsf_fft_vec_v8.bytes(m, n);
    if (b > a) a = b;
#endif
    return a;
}

void dhpsf_fft2_vec_init(dhpsf_fft2 *f, void *mem)
{
    f->vops = best();
    f->vops->init(f, mem);
}
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_unused;
#endif /* DHPSF_FFT_VEC */
