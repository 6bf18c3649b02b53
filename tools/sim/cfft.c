/* Iterative radix-2 decimation-in-time FFT with a precomputed twiddle
 * table; 2-D by rows then columns (or the reverse), columns gathered into a
 * contiguous buffer so that every butterfly runs on unit-stride data. */
#include "cfft.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TWO_PI 6.28318530717958647692

int cfft_init(cfft_plan *p, int n)
{
    int lg = 0, i;
    memset(p, 0, sizeof *p);
    if (n < 2 || n > (1 << 16) || (n & (n - 1)) != 0)
        return -1;
    while ((1 << lg) < n)
        lg++;
    p->n = n;
    p->log2n = lg;
    p->tw = malloc(sizeof(cpx) * (size_t)(n / 2));
    p->rev = malloc(sizeof(int) * (size_t)n);
    p->col = malloc(sizeof(cpx) * (size_t)n);
    if (!p->tw || !p->rev || !p->col) {
        cfft_free(p);
        return -1;
    }
    for (i = 0; i < n / 2; i++) {
        /* sin and cos of exact fractions of the circle, so the table is
         * symmetric to the last bit */
        double a = TWO_PI * (double)i / (double)n;
        p->tw[i].re = cos(a);
        p->tw[i].im = -sin(a);
    }
    for (i = 0; i < n; i++) {
        int r = 0, b;
        for (b = 0; b < lg; b++)
            if (i >> b & 1)
                r |= 1 << (lg - 1 - b);
        p->rev[i] = r;
    }
    return 0;
}

void cfft_free(cfft_plan *p)
{
    free(p->tw);
    free(p->rev);
    free(p->col);
    memset(p, 0, sizeof *p);
}

void cfft_1d(const cfft_plan *p, cpx *x, int inverse)
{
    const int n = p->n;
    const double sg = inverse ? -1.0 : 1.0; /* conjugates the twiddles */
    int i, len;
    for (i = 0; i < n; i++) {
        int r = p->rev[i];
        if (r > i) {
            cpx t = x[i];
            x[i] = x[r];
            x[r] = t;
        }
    }
    /* First stage: twiddle 1, no multiplications. */
    for (i = 0; i < n; i += 2) {
        cpx a = x[i], b = x[i + 1];
        x[i].re = a.re + b.re;
        x[i].im = a.im + b.im;
        x[i + 1].re = a.re - b.re;
        x[i + 1].im = a.im - b.im;
    }
    for (len = 4; len <= n; len <<= 1) {
        const int half = len >> 1, step = n / len;
        int s, k;
        for (s = 0; s < n; s += len) {
            cpx *lo = x + s, *hi = x + s + half;
            for (k = 0; k < half; k++) {
                const double wr = p->tw[k * step].re, wi = sg * p->tw[k * step].im;
                const double br = hi[k].re * wr - hi[k].im * wi;
                const double bi = hi[k].re * wi + hi[k].im * wr;
                hi[k].re = lo[k].re - br;
                hi[k].im = lo[k].im - bi;
                lo[k].re += br;
                lo[k].im += bi;
            }
        }
    }
}

static void columns(const cfft_plan *px, const cfft_plan *py, cpx *a, int inverse)
{
    const int nx = px->n, ny = py->n;
    int c, r;
    for (c = 0; c < nx; c++) {
        for (r = 0; r < ny; r++)
            py->col[r] = a[(size_t)r * nx + c];
        cfft_1d(py, py->col, inverse);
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
