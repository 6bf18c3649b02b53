/* The simulator's complex FFT (a tool, not the core: it allocates its plan
 * and works in double precision), on KissFFT built with double samples. The
 * core's FFT wrapper is real-input only and internal; Fourier optics needs
 * complex fields.
 *
 * Convention: forward X[k] = Σ x[n]·exp(−2πi·nk/N), inverse with +i and no
 * 1/N (the caller scales). Sizes are powers of two, 2 .. 2^16. */
#ifndef DHPSF_TOOLS_CFFT_H
#define DHPSF_TOOLS_CFFT_H

typedef struct {
    double re, im;
} cpx;

typedef struct {
    int n;
    void *fwd, *inv; /* KissFFT's plans (kiss_fft_cfg) for each direction */
    cpx *col;        /* n samples: one column while transforming a 2-D array */
    cpx *tmp;        /* n samples: the out-of-place result of one row */
} cfft_plan;

/* 0 on success; -1 when n is not a power of two in range or memory is short. */
int cfft_init(cfft_plan *p, int n);
void cfft_free(cfft_plan *p);

/* In place, length p->n. inverse: 0 forward, 1 inverse (unscaled). */
void cfft_1d(const cfft_plan *p, cpx *x, int inverse);

/*
 * In-place 2-D transform of a row-major array with rows of px->n samples and
 * py->n rows (px == py for a square). Rows outside [row_lo, row_hi) are taken
 * to be zero on input (their row transforms are skipped, the column
 * transforms still produce every row), unless out_only is set: then every
 * input row is used and only the output rows [row_lo, row_hi) are computed
 * (the others hold partial results). A pupil that covers a third of the grid
 * makes either direction a third cheaper.
 */
void cfft_2d(const cfft_plan *px, const cfft_plan *py, cpx *a, int inverse, int row_lo, int row_hi, int out_only);

#endif
