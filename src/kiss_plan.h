/* The fixed build's real-FFT plan as src/fft.c builds it: the layout of
 * struct kiss_fftr_state of KissFFT 131 (kiss_fftr.c, pinned by
 * scripts/kissfft.pin), which kiss_fftr.c keeps private. The vectorised
 * fixed transforms (fft_vec_q31_tmpl.h) read their twiddles from it, so they
 * use KissFFT's very constants. Include after kiss_fft.h. */
#ifndef DHPSF_KISS_PLAN_H
#define DHPSF_KISS_PLAN_H
struct dhpsf_kfr_state { kiss_fft_cfg substate; kiss_fft_cpx *tmpbuf; kiss_fft_cpx *super_twiddles; };
#endif
