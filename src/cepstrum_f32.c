/* The float build's part of the cepstrum estimator (cepstrum.c). */
#include <math.h>
#include "internal.h"
#include "logf_f32.h"

/* ε relative to the spectrum's peak (docs/algorithm.md §2.2): a floor 60 dB
 * down that only keeps log() finite where the spectrum vanishes */
#define LOG_FLOOR(peak) (1e-6f * (peak) + 1e-30f)

DHPSF_BODY void log_power_body(dhpsf_ctx *ctx, float peak)
{
    const float eps = LOG_FLOOR(peak);
    const int total = ctx->nh * ctx->m;
    const dhpsf_cpx *spec = ctx->s.spec;
    float *logp = ctx->s.logp;
    int i;
    /* dhpsf_logf (logf_f32.h): within 2 ulp of log, vectorised by the compiler */
    for (i = 0; i < total; i++) logp[i] = dhpsf_logf(s_power(spec[i]) + eps);
}

DHPSF_AVX_ENTRY_VOID(dhpsf_log_power, log_power_body, (dhpsf_ctx *ctx, float peak), (ctx, peak))

/* 1e-30 only keeps log() finite on an exactly zero bin; a float sum in
 * order within a run (n <= M), the runs' sums in double */
double dhpsf_log_power_sum(const dhpsf_cpx *spec, int n)
{
    float s = 0.0f;
    int i;
    for (i = 0; i < n; i++) s += dhpsf_logf(s_power(spec[i]) + 1e-30f);
    return (double)s;
}

/* a float sum within a run (n <= M), as dhpsf_log_power_sum */
double dhpsf_power_sum(const dhpsf_cpx *spec, int n)
{
    float s = 0.0f;
    int i;
    for (i = 0; i < n; i++) s += s_power(spec[i]);
    return (double)s;
}

double dhpsf_log_mean_power(double psum, int n) { return log(psum / n + 1e-30); }

double dhpsf_log_floor(float peak) { return log((double)LOG_FLOOR(peak)); }

double dhpsf_floor_mix(double d, double floored, double free_)
{
    const double w = 1.0 / (1.0 + exp(d));
    return free_ + w * (floored - free_);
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
