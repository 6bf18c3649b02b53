/* The simulator's complex FFT: KissFFT in double precision (its own build,
 * mk/tools.mk; the library's KissFFT is float or fixed and renamed), always
 * out of place into a buffer of the plan's so no call allocates. 2-D by rows
 * then columns (or the reverse), a column read with KissFFT's stride. */
#include "cfft.h"

#include <stdlib.h>
#include <string.h>

#include "kiss_fft.h"

/* cpx and kiss_fft_cpx are the same two doubles */
typedef char cpx_is_kiss_cpx[sizeof(cpx) == sizeof(kiss_fft_cpx) ? 1 : -1];

int cfft_init(cfft_plan *p, int n)
{
    memset(p, 0, sizeof *p);
    if (n < 2 || n > (1 << 16) || (n & (n - 1)) != 0)
        return -1;
    p->n = n;
    p->fwd = kiss_fft_alloc(n, 0, NULL, NULL);
    p->inv = kiss_fft_alloc(n, 1, NULL, NULL);
    p->col = malloc(sizeof(cpx) * (size_t)n);
    p->tmp = malloc(sizeof(cpx) * (size_t)n);
    if (!p->fwd || !p->inv || !p->col || !p->tmp) {
        cfft_free(p);
        return -1;
    }
    return 0;
}

void cfft_free(cfft_plan *p)
{
    kiss_fft_free(p->fwd);
    kiss_fft_free(p->inv);
    free(p->col);
    free(p->tmp);
    memset(p, 0, sizeof *p);
}

void cfft_1d(const cfft_plan *p, cpx *x, int inverse)
{
    kiss_fft(inverse ? p->inv : p->fwd, (const kiss_fft_cpx *)x, (kiss_fft_cpx *)p->tmp);
    memcpy(x, p->tmp, sizeof(cpx) * (size_t)p->n);
}

static void columns(const cfft_plan *px, const cfft_plan *py, cpx *a, int inverse)
{
    const int nx = px->n, ny = py->n;
    int c, r;
    for (c = 0; c < nx; c++) {
        kiss_fft_stride(inverse ? py->inv : py->fwd, (const kiss_fft_cpx *)(a + c), (kiss_fft_cpx *)py->col, nx);
        for (r = 0; r < ny; r++)
            a[(size_t)r * nx + c] = py->col[r];
    }
}

void cfft_2d(const cfft_plan *px, const cfft_plan *py, cpx *a, int inverse, int row_lo, int row_hi, int out_only)
{
    const int nx = px->n, ny = py->n;
    int r;
    if (row_lo < 0)
        row_lo = 0;
    if (row_hi > ny)
        row_hi = ny;
    if (!out_only) {
        for (r = 0; r < ny; r++) {
            if (r >= row_lo && r < row_hi)
                cfft_1d(px, a + (size_t)r * nx, inverse);
            else
                memset(a + (size_t)r * nx, 0, sizeof(cpx) * (size_t)nx);
        }
        columns(px, py, a, inverse);
    } else {
        columns(px, py, a, inverse);
        for (r = row_lo; r < row_hi; r++)
            cfft_1d(px, a + (size_t)r * nx, inverse);
    }
}
