/* The context: its workspace layout, its initialisation and its
 * configuration. One function (layout) both sizes and places the context, so
 * dhpsf_workspace_size and dhpsf_init can never disagree (zstd's cwksp idea). */
#include <stdint.h>
#include <string.h>
#include "internal.h"
#include "init_scalar.h"

/* bad: a size wrapped around size_t (a 32-bit target asked for gigabytes):
 * the layout is then impossible and its size 0, never a smaller number. */
typedef struct { char *base; size_t used; int bad; } carver;

static void *carve(carver *k, size_t bytes)
{
    void *p;
    const size_t a = DHPSF_WORKSPACE_ALIGN - 1;
    if (k->bad || k->used > SIZE_MAX - a) { k->bad = 1; return NULL; }
    k->used = (k->used + a) & ~a;
    if (bytes > SIZE_MAX - k->used) { k->bad = 1; return NULL; }
    p = k->base ? k->base + k->used : NULL;
    k->used += bytes;
    return p;
}

/* a·b, or SIZE_MAX (which no layout reaches) when it wraps; integers only:
 * the fixed build has no floating point */
static size_t mulsz(size_t a, size_t b)
{
    return a && b > SIZE_MAX / a ? SIZE_MAX : a * b;
}

#define CARVE(k, T, count) ((T *)carve((k), mulsz(sizeof(T), (size_t)(count))))

/* Cepstrum half-size r: the annulus' outer lag radius plus the smoothing
 * kernel, so smoothing never reads outside the stored region. */
static void derive(const dhpsf_config *cfg, int *r, int *ks)
{
    *ks = RCEIL(3 * real_get(cfg->smooth_px));
    *r = RCEIL(2 * real_get(cfg->annulus_hi_px)) + *ks + 1;
}

/* One worker's scratch (internal.h: dhpsf_scratch); s == NULL only sizes. */
static void scratch(carver *k, dhpsf_scratch *s, int m, int nh, int n, int w, int depth_only)
{
    const int reg = w * w;
#define SFIELD(dst, T, count) do { T *p_ = CARVE(k, T, count); if (s) s->dst = p_; } while (0)
    if (s) memset(s, 0, sizeof *s);
    SFIELD(tile, dhpsf_s, m * n);
    SFIELD(rowspec, dhpsf_cpx, m * nh);
    SFIELD(spec, dhpsf_cpx, nh * m);
    if (!depth_only) SFIELD(spec2, dhpsf_cpx, nh * m);
    SFIELD(logp, dhpsf_s, nh * m);
    SFIELD(colbuf, dhpsf_cpx, 2 * m);
    SFIELD(cep_rows, dhpsf_cpx, w * nh);
    SFIELD(rowout, dhpsf_s, n);
    SFIELD(cep, dhpsf_s, reg);
    SFIELD(cep_tmp, dhpsf_s, reg);
    SFIELD(sel, dhpsf_s, reg);
    if (!depth_only) {
        SFIELD(cos_a, dhpsf_s, m); SFIELD(sin_a, dhpsf_s, m);
        SFIELD(cos_b, dhpsf_s, nh); SFIELD(sin_b, dhpsf_s, nh);
        SFIELD(wf, dhpsf_s, m);
        SFIELD(ring_isnr, dhpsf_s, DHPSF_RINGS);
    }
#undef SFIELD
}

static size_t layout(char *base, const dhpsf_config *cfg, const dhpsf_calib *cal)
{
    carver k;
    int m = cfg->tile_h, n = cfg->tile_w, nh = n / 2 + 1, r, ks, w, cols_cap, slots, med, i;
    /* with workers, restoration row r runs beside the depth rows up to the
     * next restoring one (stream.c, "batches"): spare slots, a copy of the
     * lobe pairs, and the ring keeps the restoration step of
     * rows those depth rows bring in while row r still reads its tiles */
    const int pipe = !cfg->depth_only && cfg->workers > 1;
    const int ring_rows = m + (pipe ? (cfg->q / cfg->restore_q) * (m / cfg->q) : 0);
    size_t plan = dhpsf_fft2_plan_bytes(m, n);
    void *plan_mem;
    dhpsf_ctx *c;
    derive(cfg, &r, &ks);
    w = 2 * r + 1;
    med = cfg->median > 3 ? cfg->median : 3;   /* σ's neighbours: three raw rows at least */
    {
        dhpsf_axis ax;
        dhpsf_axis_setup(&ax, cfg->width, n, n / cfg->q > 0 ? n / cfg->q : 1);
        cols_cap = ax.kr1 - ax.kr0 + 1;     /* the depth grid, border tiles included */
        slots = 0;
        if (!cfg->depth_only) {
            /* the inner depth tiles under restoration tiles keep their
             * spectra; with workers, every other row keeps those of its last
             * pass's columns in spares (stream.c, slot_of) */
            dhpsf_axis rx;
            int passes;
            dhpsf_axis_setup(&rx, cfg->width, n, (cfg->q / cfg->restore_q) * (n / cfg->q));
            passes = (n + rx.step - 1) / rx.step;
            slots = rx.kd + 1 + (pipe ? (rx.kr1 - rx.kr0 + passes) / passes : 0);
        }
    }
    k.base = base; k.used = 0; k.bad = 0;
    c = CARVE(&k, dhpsf_ctx, 1);
    plan_mem = carve(&k, plan);
    if (c) {
        memset(c, 0, sizeof *c);
        c->cfg = *cfg;
        c->cal = cal;
        c->m = m; c->n = n; c->nh = nh; c->r = r; c->ks = ks;
        c->cols_cap = cols_cap;
        c->raw_rows = med;
        c->ring_rows = ring_rows;
        c->pipe = pipe;
        c->depth_plane = cfg->planes == 3 ? 1 : 0;
        c->log2_mn = 0;
        while ((1 << c->log2_mn) < m * n) c->log2_mn++;
        dhpsf_fft2_init(&c->fft, m, n, plan_mem, plan);
    }
#define FIELD(dst, T, count) do { T *p_ = CARVE(&k, T, count); if (c) c->dst = p_; } while (0)
    scratch(&k, c ? &c->s : NULL, m, nh, n, w, cfg->depth_only);
    FIELD(locus, unsigned char, w * w);
    FIELD(ring_of, unsigned char, nh * m);   /* the texture test and the Wiener filter's rings */
    if (!cfg->depth_only) {
        FIELD(g_m, dhpsf_s, m); FIELD(g_n, dhpsf_s, nh);
        FIELD(acc, dhpsf_s, mulsz(mulsz((size_t)cfg->planes, (size_t)m), (size_t)cfg->width));
        FIELD(wx, dhpsf_s, cfg->width);
        FIELD(row_out, float, cfg->width);
    }
    FIELD(wscratch, dhpsf_scratch, cfg->workers);
    FIELD(views, dhpsf_ctx, cfg->workers);
    FIELD(wfft, dhpsf_fft2, cfg->workers);
    if (c) { c->wscratch[0] = c->s; c->wfft[0] = c->fft; }
    for (i = 1; i < cfg->workers; i++) {
        void *pm = carve(&k, plan);
        scratch(&k, c ? &c->wscratch[i] : NULL, m, nh, n, w, cfg->depth_only);
        if (c) dhpsf_fft2_init(&c->wfft[i], m, n, pm, plan);
    }
    if (!cfg->depth_only) {
        FIELD(slots, dhpsf_slot, slots);
        for (i = 0; i < slots; i++) {
            dhpsf_cpx *p_ = CARVE(&k, dhpsf_cpx, mulsz((size_t)nh, (size_t)m));
            if (c) c->slots[i].spec = p_;
        }
    }
    FIELD(win_m, dhpsf_s, m);
    FIELD(win_n, dhpsf_s, n);
    FIELD(gauss, dhpsf_s, 2 * ks + 1);
    FIELD(ring, dhpsf_s, mulsz(mulsz((size_t)cfg->planes, (size_t)ring_rows), (size_t)cfg->width));
    FIELD(col_j0, int, cfg->width);
    FIELD(col_f, dhpsf_s, cfg->width);
    FIELD(raw, dhpsf_est, med * cols_cap);
    FIELD(fin, dhpsf_est, DHPSF_FIN_ROWS * cols_cap);
    FIELD(tiles_out, dhpsf_tile, cols_cap);
    FIELD(zsel, dhpsf_s, med * med);
    FIELD(res_theta, dhpsf_s, cols_cap);
    FIELD(res_p, dhpsf_s, cols_cap);
    FIELD(res_z, dhpsf_s, cols_cap);
    if (pipe) {
        FIELD(snap_theta, dhpsf_s, cols_cap);
        FIELD(snap_p, dhpsf_s, cols_cap);
        FIELD(snap_z, dhpsf_s, cols_cap);
    }
#if DHPSF_FIXED
    /* the calibration in Q formats, converted once (setup_q31.c) */
    FIELD(qtab, int32_t, (size_t)cal->n * (cal->channels == 3 ? 9 : 3));
#endif
    FIELD(row_depth, float, cfg->width);
    FIELD(row_conf, float, cfg->width);
    FIELD(row_sigma, float, cfg->width);
    FIELD(vcol, dhpsf_vcol, cols_cap);
    FIELD(irow_depth, uint16_t, cfg->width);
    FIELD(irow_conf, uint16_t, cfg->width);
    FIELD(irow_sigma, uint16_t, cfg->width);
    if (!cfg->depth_only) FIELD(irow_out, int32_t, cfg->width);
    FIELD(itiles, dhpsf_tile_int, cols_cap);
#undef FIELD
    /* headroom: the end is rounded up too */
    return k.bad || k.used > SIZE_MAX - DHPSF_WORKSPACE_ALIGN ? 0 : k.used + DHPSF_WORKSPACE_ALIGN;
}

size_t dhpsf_workspace_size(const dhpsf_config *cfg, const dhpsf_calib *cal)
{
    dhpsf_config c;
    if (!cfg || !cal) return 0;
    c = *cfg;
    if (dhpsf_config_resolve(&c, cal) != DHPSF_OK) return 0;
    return layout(NULL, &c, cal);
}

dhpsf_err dhpsf_init(void *ws, size_t size, const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_ctx **out)
{
    dhpsf_config c;
    dhpsf_ctx *ctx;
    dhpsf_err e;
    size_t need;
    if (out) *out = NULL;
    if (!ws || !cfg || !cal || !out) return DHPSF_ERR_ARG;
    if (((uintptr_t)ws) % DHPSF_WORKSPACE_ALIGN) return DHPSF_ERR_ALIGN;
    c = *cfg;
    e = dhpsf_config_resolve(&c, cal);
    if (e) return e;
    need = layout(NULL, &c, cal);
    if (need == 0 || size < need) return DHPSF_ERR_SIZE;   /* 0: more than size_t can address */
    layout((char *)ws, &c, cal);
    ctx = (dhpsf_ctx *)ws;
    dhpsf_axis_setup(&ctx->ax, c.width, ctx->n, ctx->n / c.q);
    ctx->rr = c.q / c.restore_q;
    dhpsf_axis_setup(&ctx->rx, c.width, ctx->n, ctx->rr * (ctx->n / c.q));
    dhpsf_setup(ctx);
    ctx->magic = DHPSF_CTX_MAGIC;
    *out = ctx;
    return DHPSF_OK;
}

const dhpsf_config *dhpsf_get_config(const dhpsf_ctx *ctx) { return DHPSF_CTX_OK(ctx) ? &ctx->cfg : NULL; }
