/* Radial frequency rings of the noise-adaptive Wiener filter (wiener_*.c),
 * shared by both builds: integer arithmetic only, so the float and fixed
 * builds put every bin in the same ring. Ring i holds the bins with
 * i ≤ 90·ρ < i + 1, ρ = √((k/M)² + (c/N)²) cycles/px (the corner, ρ = 0.707,
 * is ring 63). */
#include "internal.h"

void dhpsf_rings_setup(dhpsf_ctx *ctx)
{
    const int m = ctx->m, n = ctx->n, nh = ctx->nh;
    const int64_t mn2 = (int64_t)m * m * n * n;
    int c, k, i;
    for (i = 0; i < DHPSF_RINGS; i++) ctx->ring_count[i] = 0;
    for (c = 0; c < nh; c++)
        for (k = 0; k < m; k++) {
            const int64_t ks = k < m / 2 ? k : k - m;
            const int64_t q = 8100 * (ks * ks * n * n + (int64_t)c * c * m * m);   /* (90ρ)²·(MN)² */
            int r = 0;
            while (r + 1 < DHPSF_RINGS && (int64_t)(r + 1) * (r + 1) * mn2 <= q) r++;
            ctx->ring_of[(size_t)c * m + k] = (unsigned char)r;
            ctx->ring_count[r]++;
        }
    ctx->ring_noise = DHPSF_NOISE_RING;
}
