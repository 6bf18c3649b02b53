/* Workspace layout. One function both sizes and places the context, so
 * dhpsf_workspace_size and dhpsf_init can never disagree (zstd's cwksp idea). */
#include <math.h>
#include <string.h>
#include "internal.h"

typedef struct { char *base; size_t used; } carver;

static void *carve(carver *k, size_t bytes)
{
    void *p;
    k->used = (k->used + (DHPSF_WORKSPACE_ALIGN - 1)) & ~(size_t)(DHPSF_WORKSPACE_ALIGN - 1);
    p = k->base ? k->base + k->used : NULL;
    k->used += bytes;
    return p;
}

#define CARVE(k, T, count) ((T *)carve((k), sizeof(T) * (size_t)(count)))

/* Cepstrum half-size r: the annulus' outer lag radius plus the smoothing
 * kernel, so smoothing never reads outside the stored region. */
static void derive(const dhpsf_config *cfg, int *r, int *ks)
{
    *ks = (int)ceilf(3.0f * cfg->smooth_px);
    *r = (int)ceilf(2.0f * cfg->annulus_hi_px) + *ks + 1;
}

size_t dhpsf_layout(dhpsf_ctx *ctx, char *base, const dhpsf_config *cfg, const dhpsf_calib *cal)
{
    carver k;
    int m = cfg->tile_h, n = cfg->tile_w, nh = n / 2 + 1, r, ks, w, reg, cols_cap, med;
    size_t plan = dhpsf_fft2_plan_bytes(m, n);
    void *plan_mem;
    dhpsf_ctx *c;
    (void)cal; (void)ctx;   /* the context is carved from base itself */
    derive(cfg, &r, &ks);
    w = 2 * r + 1;
    reg = w * w;
    med = cfg->median;
    cols_cap = (cfg->width - n) / (n / cfg->q > 0 ? n / cfg->q : 1) + 1;
    k.base = base; k.used = 0;
    c = CARVE(&k, dhpsf_ctx, 1);
    plan_mem = carve(&k, plan);
    if (c) {
        memset(c, 0, sizeof *c);
        c->cfg = *cfg;
        c->cal = cal;
        c->m = m; c->n = n; c->nh = nh; c->r = r; c->ks = ks;
        c->cols_cap = cols_cap;
        c->raw_rows = med;
        c->depth_plane = cfg->planes == 3 ? 1 : 0;
        dhpsf_fft2_init(&c->fft, m, n, plan_mem, plan);
    }
#define FIELD(dst, T, count) do { T *p_ = CARVE(&k, T, count); if (c) c->dst = p_; } while (0)
    FIELD(s.tile, float, m * n);
    FIELD(s.rowspec, dhpsf_cpx, m * nh);
    FIELD(s.spec, dhpsf_cpx, nh * m);
    if (!cfg->depth_only) FIELD(s.spec2, dhpsf_cpx, nh * m);
    FIELD(s.logp, float, nh * m);
    FIELD(s.colbuf, dhpsf_cpx, 2 * m);
    FIELD(s.cep_rows, dhpsf_cpx, w * nh);
    FIELD(s.rowout, float, n);
    FIELD(s.cep, float, reg);
    FIELD(s.cep_tmp, float, reg);
    FIELD(s.sel, float, reg);
    if (!cfg->depth_only) {
        FIELD(s.cos_a, float, m); FIELD(s.sin_a, float, m);
        FIELD(s.cos_b, float, nh); FIELD(s.sin_b, float, nh);
        FIELD(s.wf, float, m);
        FIELD(g_m, float, m); FIELD(g_n, float, nh);
        FIELD(acc, float, (size_t)cfg->planes * m * cfg->width);
        FIELD(wx, float, cfg->width);
    }
    FIELD(win_m, float, m);
    FIELD(win_n, float, n);
    FIELD(gauss, float, 2 * ks + 1);
    FIELD(ring, float, (size_t)cfg->planes * m * cfg->width);
    FIELD(col_j0, int, cfg->width);
    FIELD(col_f, float, cfg->width);
    FIELD(raw, dhpsf_tile, med * cols_cap);
    FIELD(fin, dhpsf_tile, 2 * cols_cap);
    FIELD(zsel, float, med * med);
    FIELD(res_theta, float, cols_cap);
    FIELD(res_p, float, cols_cap);
    FIELD(res_z, float, cols_cap);
    FIELD(row_depth, float, cfg->width);
    FIELD(row_conf, float, cfg->width);
#undef FIELD
    return k.used + DHPSF_WORKSPACE_ALIGN;   /* headroom: the end is rounded up too */
}

size_t dhpsf_workspace_size(const dhpsf_config *cfg, const dhpsf_calib *cal)
{
    dhpsf_config c;
    if (!cfg || !cal) return 0;
    c = *cfg;
    if (dhpsf_config_resolve(&c, cal) != DHPSF_OK) return 0;
    return dhpsf_layout(NULL, NULL, &c, cal);
}
