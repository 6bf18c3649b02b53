/* Configuration defaults: a user who only has a calibration gets sensible
 * parameters. Derivations follow docs/algorithm.md §2–3. Written on dhpsf_real
 * (init_scalar.h) so that the fixed build resolves them without floating point. */
#include "dhpsf/dhpsf.h"
#include "init_scalar.h"

static int is_pow2(int v) { return v > 0 && (v & (v - 1)) == 0; }

#define G real_get

/* The confidence threshold: the peak's margin over its strongest rival in
 * robust-spread units (cepstrum_*.c). Chosen on the development cases of
 * make eval (docs/accuracy.md: the confidence curve), never the held-out. */
#define DHPSF_CONF_MIN_DEFAULT 1
/* nats of band log power over the noise band's (docs/accuracy.md: chosen on the development cases) */
#define DHPSF_TEX_MIN_DEFAULT 1.0
/* mm: the largest error bar a valid tile or pixel may carry. Chosen on the development cases
 * (eval/sigma_fit.py --sweep, docs/accuracy.md): the smallest limit whose pooled within ±2 mm
 * is within one point of no limit's (47.9 % against 48.5 %; 10 mm: 47.4 %, 8 mm: 47.0 %) */
#define DHPSF_MAX_SIGMA_DEFAULT 12.0

/* Reports the rejected member; `given` is the caller's value (0 = defaulted). */
static dhpsf_err reject(dhpsf_problem *why, dhpsf_err code, const char *field, int given, const char *rule)
{
    if (why) {
        why->field = field;
        why->index = -1;
        why->calib = 0;
        why->defaulted = !given;
        why->rule = rule;
    }
    return code;
}
#define BAD(code, field, given, rule) return reject(why, (code), (field), (given), (rule))

/* Resolves *c in place (dhpsf_config_resolve) and reports what failed. */
static dhpsf_err resolve(dhpsf_config *c, const dhpsf_calib *cal, dhpsf_problem *why)
{
    dhpsf_err e;
    int big, small;
    dhpsf_real lo, hi, sm, sig, snr, conf, tex, msig;
    const dhpsf_config u = *c;   /* what the caller gave */
    if (why) { why->field = NULL; why->index = -1; why->calib = 0; why->defaulted = 0; why->rule = NULL; }
    e = dhpsf_calib_check(cal, why);
    if (e) return e;
    if (c->planes == 0) c->planes = 1;
    if (c->tile_w == 0) c->tile_w = cal->tile ? cal->tile : 256;
    if (c->tile_h == 0) c->tile_h = cal->tile ? cal->tile : 256;
    /* a calibration's q = 1 only suits depth-only processing (windows must overlap to restore) */
    if (c->q == 0) c->q = (cal->q >= 2 || (cal->q == 1 && c->depth_only)) ? cal->q : 4;
    big = c->tile_w > c->tile_h ? c->tile_w : c->tile_h;
    small = c->tile_w < c->tile_h ? c->tile_w : c->tile_h;
    /* Annulus: the separations the table spans, with room for noise. */
    lo = G(c->annulus_lo_px);
    if (real_is_zero(c->annulus_lo_px))
        lo = G(cal->annulus_hi_px) > 0 ? G(cal->annulus_lo_px) : RMUL(REAL(0.85), G(cal->p_min_px));
    hi = G(c->annulus_hi_px);
    if (real_is_zero(c->annulus_hi_px))
        hi = G(cal->annulus_hi_px) > 0 ? G(cal->annulus_hi_px) : RMUL(REAL(1.15), G(cal->p_max_px));
    sm = G(c->smooth_px);
    if (real_is_zero(c->smooth_px)) {
        sm = G(cal->smooth_px) > 0 ? G(cal->smooth_px) : RMUL(REAL(0.75), G(cal->sigma_px));
        if (sm < REAL(0.5)) sm = REAL(0.5);
    }
    /* σ̂ = max(M,N)/(2πσ): the spectral width of the calibrated lobe, a
     * Gaussian of σ px (for the paper's σ ≈ 2.4 px at M = 256: 17, its 18). */
    sig = G(c->wiener_sigma);
    if (real_is_zero(c->wiener_sigma)) sig = RDIV(RINT(big), RMUL(REAL(6.2831853), G(cal->sigma_px)));
    /* SNR 0: measured per tile from the frame's own noise (wiener_*.c); a
     * calibration may still fix one */
    snr = G(c->wiener_snr);
    if (real_is_zero(c->wiener_snr)) snr = G(cal->wiener_snr) > 0 ? G(cal->wiener_snr) : 0;
    conf = G(c->conf_min);
    if (real_is_zero(c->conf_min)) conf = G(cal->conf_min) > 0 ? G(cal->conf_min) : REAL(DHPSF_CONF_MIN_DEFAULT);
    else if (conf < 0 && real_finite(c->conf_min)) conf = REAL(-1);   /* stays negative: resolving twice keeps it */
    tex = G(c->tex_min);
    if (real_is_zero(c->tex_min)) tex = REAL(DHPSF_TEX_MIN_DEFAULT);
    else if (tex < 0 && real_finite(c->tex_min)) tex = REAL(-1);
    msig = G(c->max_sigma_mm);
    if (real_is_zero(c->max_sigma_mm)) msig = REAL(DHPSF_MAX_SIGMA_DEFAULT);
    else if (msig < 0 && real_finite(c->max_sigma_mm)) msig = REAL(-1);
    if (c->restore_q == 0 || c->depth_only) c->restore_q = c->q;
    /* with the error bar and the pixels' hypotheses, on the development cases
     * (docs/accuracy.md): at M = 256 the 3x3 median costs (48.5 % within ±2 mm
     * without, 46.2 % with), at M = 128 it still helps (41.6 % with, 39.8 %
     * without): smaller windows give noisier tiles. Larger tiles than 256 were
     * not measured and follow 256's. */
    if (c->median == 0) c->median = (c->tile_w < 256 || c->tile_h < 256) ? 3 : 1;
    if (c->peak == 0) c->peak = DHPSF_PEAK_FIT;
    if (c->workers == 0) c->workers = 1;
    c->annulus_lo_px = real_put(lo);
    c->annulus_hi_px = real_put(hi);
    c->smooth_px = real_put(sm);
    c->wiener_sigma = real_put(sig);
    c->wiener_snr = real_put(snr);
    c->conf_min = real_put(conf);
    c->tex_min = real_put(tex);
    c->max_sigma_mm = real_put(msig);

    if (c->width < 1 || c->width > 65536) BAD(DHPSF_ERR_ARG, "width", 1, "in [1, 65536] px");
    if (c->planes != 1 && c->planes != 3) BAD(DHPSF_ERR_FORMAT, "planes", u.planes, "1 or 3");
    if (c->depth_only != 0 && c->depth_only != 1) BAD(DHPSF_ERR_ARG, "depth_only", 1, "0 or 1");
    if (!is_pow2(c->tile_w) || c->tile_w < 32 || c->tile_w > 1024)
        BAD(DHPSF_ERR_ARG, "tile_w", u.tile_w, "a power of two in [32, 1024]");
    if (!is_pow2(c->tile_h) || c->tile_h < 32 || c->tile_h > 1024)
        BAD(DHPSF_ERR_ARG, "tile_h", u.tile_h, "a power of two in [32, 1024]");
    if (c->width < c->tile_w) BAD(DHPSF_ERR_FRAME_SIZE, "width", 1, "at least tile_w");
    if (c->q < 1 || c->q > 8) BAD(DHPSF_ERR_ARG, "q", u.q, "in [1, 8]");
    if (!c->depth_only && c->q < 2) BAD(DHPSF_ERR_ARG, "q", u.q, "at least 2 unless depth_only (windows must overlap)");
    if (!c->depth_only && (c->restore_q < 2 || c->restore_q > c->q || c->q % c->restore_q))
        BAD(DHPSF_ERR_ARG, "restore_q", u.restore_q, "in [2, q] and dividing q");
    if (!(lo > 0)) BAD(DHPSF_ERR_ARG, "annulus_lo_px", !real_is_zero(u.annulus_lo_px), "above 0 px");
    if (!(hi > lo)) BAD(DHPSF_ERR_ARG, "annulus_hi_px", !real_is_zero(u.annulus_hi_px), "above annulus_lo_px");
    /* the annulus (radius 2p) plus smoothing must stay well inside the tile */
    if (!(2 * hi + 3 * sm + RINT(2) < RINT(small) / 2))
        BAD(DHPSF_ERR_ARG, "annulus_hi_px", !real_is_zero(u.annulus_hi_px),
            "small enough for the tile: 2*annulus_hi_px + 3*smooth_px + 2 < min(tile_w, tile_h)/2");
    if (!(sm >= REAL(0.25) && sm <= REAL(16)))
        BAD(DHPSF_ERR_ARG, "smooth_px", !real_is_zero(u.smooth_px), "in [0.25, 16] px");
    if (!(sig >= REAL(0.5) && sig <= REAL(1e4)))
        BAD(DHPSF_ERR_ARG, "wiener_sigma", !real_is_zero(u.wiener_sigma), "in [0.5, 1e4]");
    if (!(snr == 0 || (snr >= REAL(1) && snr <= REAL(1e6))))
        BAD(DHPSF_ERR_ARG, "wiener_snr", !real_is_zero(u.wiener_snr), "0 (measured per tile) or in [1, 1e6]");
    if (c->median != 1 && c->median != 3 && c->median != 5) BAD(DHPSF_ERR_ARG, "median", u.median, "1, 3 or 5");
    if (c->peak != DHPSF_PEAK_FIT && c->peak != DHPSF_PEAK_COG)
        BAD(DHPSF_ERR_ARG, "peak", u.peak, "DHPSF_PEAK_FIT or DHPSF_PEAK_COG");
    if (!(tex == REAL(-1) || (tex > 0 && tex <= REAL(100))))
        BAD(DHPSF_ERR_ARG, "tex_min", !real_is_zero(u.tex_min), "negative (no test) or in (0, 100] nats");
    if (!(conf == REAL(-1) || (conf >= 0 && conf <= REAL(1e6)))) BAD(DHPSF_ERR_ARG, "conf_min", !real_is_zero(u.conf_min), "in [0, 1e6]");
    if (!(msig == REAL(-1) || (msig > 0 && msig <= REAL(1e6))))
        BAD(DHPSF_ERR_ARG, "max_sigma_mm", !real_is_zero(u.max_sigma_mm), "negative (no limit) or in (0, 1e6] mm");
    if (c->workers < 1 || c->workers > DHPSF_MAX_WORKERS)
        BAD(DHPSF_ERR_ARG, "workers", u.workers, "in [1, DHPSF_MAX_WORKERS] (64)");
    return DHPSF_OK;
}

dhpsf_err dhpsf_config_resolve(dhpsf_config *cfg, const dhpsf_calib *cal)
{
    if (!cfg || !cal) return DHPSF_ERR_ARG;
    return resolve(cfg, cal, NULL);
}

dhpsf_err dhpsf_config_check(const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_problem *why)
{
    dhpsf_config c;
    if (!cfg) return reject(why, DHPSF_ERR_ARG, "config", 1, "not NULL");
    if (!cal) {
        dhpsf_err e = reject(why, DHPSF_ERR_ARG, "calib", 1, "not NULL");
        if (why) why->calib = 1;
        return e;
    }
    c = *cfg;
    return resolve(&c, cal, why);
}
