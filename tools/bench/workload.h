/* make bench's workload, written once for the two programs that run it:
 * dhpsf-bench (wall-clock against FFTW, callgrind) and dhpsf-frames (the
 * public API only, for targets without FFTW: make bench-aarch64). Both must
 * process the same frame with the same calibration, or their instruction
 * counts would not compare. Header-only: each program has its own generator
 * state, and the image takes the first draws in both. */
#ifndef DHPSF_BENCH_WORKLOAD_H
#define DHPSF_BENCH_WORKLOAD_H

#include <stdint.h>
#include <string.h>
#include "dhpsf/dhpsf.h"

#define W 1024
#define H 1024
#define TILE 256

static unsigned long long rng = 0x9e3779b97f4a7c15ull;
static float urand(void)
{
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return (float)((rng >> 11) * (1.0 / 9007199254740992.0));
}

/* A two-sample calibration (θ 5..175° over 950..1050 mm, p 6.5..7.5 px,
 * σ 1.3 px) into *cal, and W×H×3 bytes of uniform noise in 40..210 into img. */
static void bench_workload(dhpsf_calib *cal, uint8_t *img)
{
    static float z[2] = { 950.0f, 1050.0f }, th[2] = { 5.0f, 175.0f }, pp[2] = { 6.5f, 7.5f };
    long i;
    memset(cal, 0, sizeof *cal);
    cal->n = 2; cal->z_mm = z; cal->theta_deg = th; cal->p_px = pp;
    cal->sigma_px = 1.3f; cal->theta_min_deg = 5.0f; cal->theta_max_deg = 175.0f;
    cal->p_min_px = 6.5f; cal->p_max_px = 7.5f;
    for (i = 0; i < (long)W * H * 3; i++) img[i] = (uint8_t)(40.0f + 170.0f * urand());
}

#endif
