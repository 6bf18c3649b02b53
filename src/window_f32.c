/* Analysis window and the Gaussian lobe model of the Wiener filter. */
#include <math.h>
#include "internal.h"

/* 1-D Hann, w(m) = ½[1 − cos(2πm/(len−1))] (docs/algorithm.md §2.1); the 2-D
 * window is the outer product of two of these. */
void dhpsf_hann_f32(float *w, int len)
{
    int i;
    for (i = 0; i < len; i++)
        w[i] = (float)(0.5 * (1.0 - cos(6.283185307179586 * (double)i / (double)(len - 1))));
}

/* Ĥ0 factor along one axis: exp(−(k·scale/len)² / (2σ̂²)), k the frequency
 * index (signed when signed_index: indices ≥ len/2 are negative). scale =
 * max(M, N) makes σ̂ the paper's index-unit width for square tiles and keeps
 * the same physical lobe width for rectangular ones. */
void dhpsf_gauss_freq_f32(float *g, int len, int count, int scale, float sigma_hat, int signed_index)
{
    int i;
    for (i = 0; i < count; i++) {
        int k = (signed_index && i >= len / 2) ? i - len : i;
        double f = (double)k * (double)scale / (double)len;
        g[i] = (float)exp(-(f * f) / (2.0 * (double)sigma_hat * (double)sigma_hat));
    }
}

