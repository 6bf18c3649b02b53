/* Deterministic random streams (splitmix64) for textures, noise and jitter. */
#include "sim.h"

/* splitmix64 as a stream: its output mixer is strong enough that a counter
 * through it is a good generator, and hashing (seed, purpose, index) gives
 * independent streams so one option change does not reshuffle everything. */
uint64_t mix64(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
}

void rng_seed(rng_t *r, uint64_t seed, uint64_t stream)
{
    r->s = mix64(seed * 0x9e3779b97f4a7c15ULL + mix64(stream + 0x632be59bd9b4e019ULL));
    r->have_gauss = 0;
    r->gauss = 0.0;
}

static uint64_t rng_next(rng_t *r)
{
    r->s += 0x9e3779b97f4a7c15ULL;
    return mix64(r->s);
}

/* Uniform in [0, 1) with 53 random bits. */
double rng_uniform(rng_t *r)
{
    return (double)(rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

/* Standard normal, Box-Muller (both values used). */
double rng_gauss(rng_t *r)
{
    if (r->have_gauss) {
        r->have_gauss = 0;
        return r->gauss;
    }
    double u1 = 1.0 - rng_uniform(r); /* (0, 1]: log is finite */
    double u2 = rng_uniform(r);
    double rad = sqrt(-2.0 * log(u1));
    r->gauss = rad * sin(2.0 * PI * u2);
    r->have_gauss = 1;
    return rad * cos(2.0 * PI * u2);
}

/* Poisson: inversion by sequential search for small means (exact), normal
 * approximation above, where its error is far below the shot noise itself. */
double rng_poisson(rng_t *r, double mean)
{
    if (!(mean > 0.0))
        return 0.0;
    if (mean < 30.0) {
        double u = rng_uniform(r);
        double p = exp(-mean), cdf = p;
        int k = 0;
        while (u > cdf && k < 1000) {
            k++;
            p *= mean / k;
            cdf += p;
        }
        return (double)k;
    }
    double v = floor(mean + sqrt(mean) * rng_gauss(r) + 0.5);
    return v < 0.0 ? 0.0 : v;
}
