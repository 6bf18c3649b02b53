/* The float build's part of the cepstrum estimator (cepstrum.c). */
#include <math.h>
#include "internal.h"
#include "logf_f32.h"

DHPSF_BODY void log_power_body(dhpsf_ctx *ctx, float peak)
{
    /* ε relative to the spectrum's peak (docs/algorithm.md §2.2): a floor 60 dB
     * down that only keeps log() finite where the spectrum vanishes */
    const float eps = 1e-6f * peak + 1e-30f;
    const int total = ctx->nh * ctx->m;
    const dhpsf_cpx *spec = ctx->s.spec;
    float *logp = ctx->s.logp;
    int i;
    /* dhpsf_logf (logf_f32.h): within 2 ulp of log, vectorised by the compiler */
    for (i = 0; i < total; i++) logp[i] = dhpsf_logf(s_power(spec[i]) + eps);
}

DHPSF_AVX_ENTRY_VOID(dhpsf_log_power, log_power_body, (dhpsf_ctx *ctx, float peak), (ctx, peak))

float dhpsf_log_peak(float x) { return logf(x); }

void dhpsf_peak_polar(float su, float sv, float *theta, float *p)
{
    float th = atan2f(sv, su) * 57.29577951f;
    if (th < 0.0f) th += 180.0f;
    if (th >= 180.0f) th -= 180.0f;
    *theta = th;
    *p = 0.5f * sqrtf(su * su + sv * sv);
}
