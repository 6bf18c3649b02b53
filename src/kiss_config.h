/*
 * Force-included when KissFFT is compiled into libdhpsf, and before
 * kiss_fft.h in src/fft.c.
 *  - The sample type is fixed here, never by the caller's flags, so the
 *    public header cannot silently disagree with the library.
 *  - Every allocation KissFFT could make goes to a function that returns
 *    NULL: the library links no malloc/free at all (tests check with nm).
 *    We only call it out of place on power-of-two sizes with caller memory,
 *    the paths that never allocate.
 *  - Its public symbols are renamed so a firmware that links its own KissFFT
 *    does not collide with ours.
 */
#ifndef DHPSF_KISS_CONFIG_H
#define DHPSF_KISS_CONFIG_H
#include <stddef.h>
#ifndef NDEBUG
#define NDEBUG 1
#endif
#if DHPSF_FIXED
#define FIXED_POINT 32
#else
#define kiss_fft_scalar float
#endif
void *dhpsf_kiss_no_malloc(size_t n);
void dhpsf_kiss_no_free(void *p);
#define KISS_FFT_MALLOC dhpsf_kiss_no_malloc
#define KISS_FFT_FREE dhpsf_kiss_no_free
#define kiss_fft_alloc dhpsf_kf_alloc
#define kiss_fft dhpsf_kf_run
#define kiss_fft_stride dhpsf_kf_stride
#define kiss_fft_cleanup dhpsf_kf_cleanup
#define kiss_fft_next_fast_size dhpsf_kf_next_fast_size
#define kiss_fftr_alloc dhpsf_kfr_alloc
#define kiss_fftr dhpsf_kfr_run
#define kiss_fftri dhpsf_kfr_inverse
#endif
