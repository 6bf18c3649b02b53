/* The vectorised transforms with 8 lanes for x86-64 CPUs with AVX (see
 * fft_vec_f32.c, which picks this variant at run time when the CPU has it).
 * Only the functions of this file are built for AVX, so the library still
 * runs on any x86-64. AVX without FMA; results differ from the 4-lane
 * variant's in the last bits only (a row shares its complex FFT with another
 * partner row), within the float build's golden bounds. One machine always
 * picks the same variant, so outputs stay bit-identical for any worker count. */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "fft.h"

#if DHPSF_FFT_AVX
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx"))), apply_to = function)
#else
#pragma GCC target("avx")
#endif
#define V 8
#define VEC(name) name##_v8
#include "fft_vec_tmpl.h"
#if defined(__clang__)
#pragma clang attribute pop
#endif
#else
/* ISO C wants a declaration in every translation unit */
typedef int dhpsf_fft_vec_avx_unused;
#endif
