/* Configuration defaults: a user who only has a calibration gets sensible
 * parameters. Derivations follow ALGORITHM.md §2–3. */
#include <math.h>
#include "dhpsf/dhpsf.h"

static int is_pow2(int v) { return v > 0 && (v & (v - 1)) == 0; }

dhpsf_err dhpsf_config_resolve(dhpsf_config *c, const dhpsf_calib *cal)
{
    dhpsf_err e;
    int big;
    if (!c || !cal) return DHPSF_ERR_ARG;
    e = dhpsf_calib_validate(cal);
    if (e) return e;
    if (c->planes == 0) c->planes = 1;
    if (c->tile_w == 0) c->tile_w = cal->tile ? cal->tile : 256;
    if (c->tile_h == 0) c->tile_h = cal->tile ? cal->tile : 256;
    if (c->q == 0) c->q = cal->q ? cal->q : 4;
    /* Annulus: the separations the table spans, with room for noise. */
    if (c->annulus_lo_px == 0.0f)
        c->annulus_lo_px = cal->annulus_hi_px > 0.0f ? cal->annulus_lo_px : 0.85f * cal->p_min_px;
    if (c->annulus_hi_px == 0.0f)
        c->annulus_hi_px = cal->annulus_hi_px > 0.0f ? cal->annulus_hi_px : 1.15f * cal->p_max_px;
    if (c->smooth_px == 0.0f)
        c->smooth_px = cal->smooth_px > 0.0f ? cal->smooth_px : fmaxf(0.5f, 0.75f * cal->sigma_px);
    big = c->tile_w > c->tile_h ? c->tile_w : c->tile_h;
    /* σ̂ a little above the lobe's own spectral width avoids ringing. */
    if (c->wiener_sigma == 0.0f) c->wiener_sigma = 1.2f * (float)big / (6.2831853f * cal->sigma_px);
    if (c->wiener_snr == 0.0f) c->wiener_snr = cal->wiener_snr > 0.0f ? cal->wiener_snr : 33.0f;
    if (c->median == 0) c->median = 3;
    if (c->peak == 0) c->peak = DHPSF_PEAK_FIT;
    if (c->conf_min == 0.0f) c->conf_min = cal->conf_min > 0.0f ? cal->conf_min : 6.0f;
    else if (c->conf_min < 0.0f) c->conf_min = 0.0f;

    if (c->width < 1 || c->width > 65536) return DHPSF_ERR_ARG;
    if (c->planes != 1 && c->planes != 3) return DHPSF_ERR_FORMAT;
    if (c->depth_only != 0 && c->depth_only != 1) return DHPSF_ERR_ARG;
    if (!is_pow2(c->tile_w) || !is_pow2(c->tile_h) || c->tile_w < 32 || c->tile_h < 32 ||
        c->tile_w > 1024 || c->tile_h > 1024)
        return DHPSF_ERR_ARG;
    if (c->width < c->tile_w) return DHPSF_ERR_FRAME_SIZE;
    if (c->q < 1 || c->q > 8 || (!c->depth_only && c->q < 2)) return DHPSF_ERR_ARG;
    if (!(c->annulus_lo_px > 0.0f) || !(c->annulus_hi_px > c->annulus_lo_px)) return DHPSF_ERR_ARG;
    /* the annulus (radius 2p) plus smoothing must stay well inside the tile */
    {
        int small = c->tile_w < c->tile_h ? c->tile_w : c->tile_h;
        if (!(2.0f * c->annulus_hi_px + 3.0f * c->smooth_px + 2.0f < 0.5f * (float)small))
            return DHPSF_ERR_ARG;
    }
    if (!(c->smooth_px >= 0.25f && c->smooth_px <= 16.0f)) return DHPSF_ERR_ARG;
    if (!(c->wiener_sigma > 0.0f && c->wiener_sigma <= 1e4f)) return DHPSF_ERR_ARG;
    if (!(c->wiener_snr > 0.0f && c->wiener_snr <= 1e6f)) return DHPSF_ERR_ARG;
    if (c->median != 1 && c->median != 3 && c->median != 5) return DHPSF_ERR_ARG;
    if (c->peak != DHPSF_PEAK_FIT && c->peak != DHPSF_PEAK_COG) return DHPSF_ERR_ARG;
    if (!(c->conf_min >= 0.0f && c->conf_min <= 1e6f)) return DHPSF_ERR_ARG;
    return DHPSF_OK;
}
