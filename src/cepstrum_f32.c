/* The float build's part of the cepstrum estimator (cepstrum.c). */
#include <math.h>
#include "internal.h"

void dhpsf_log_power(dhpsf_ctx *ctx)
{
    dhpsf_scratch *s = &ctx->s;
    const int total = ctx->nh * ctx->m;
    float peak = 0.0f, eps;
    int i;
    for (i = 0; i < total; i++) {
        const dhpsf_cpx z = s->spec[i];
        const float pw = z.r * z.r + z.i * z.i;
        s->logp[i] = pw;
        if (pw > peak) peak = pw;
    }
    /* ε relative to the spectrum's peak (docs/algorithm.md §2.2): a floor 60 dB
     * down that only keeps log() finite where the spectrum vanishes */
    eps = 1e-6f * peak + 1e-30f;
    for (i = 0; i < total; i++) s->logp[i] = logf(s->logp[i] + eps);
}

float dhpsf_log_peak(float x) { return logf(x); }

void dhpsf_peak_polar(float su, float sv, float *theta, float *p)
{
    float th = atan2f(sv, su) * 57.29577951f;
    if (th < 0.0f) th += 180.0f;
    if (th >= 180.0f) th -= 180.0f;
    *theta = th;
    *p = 0.5f * sqrtf(su * su + sv * sv);
}
