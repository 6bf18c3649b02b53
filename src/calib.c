/* Calibration table: strict text parser, writer, validation and θ -> z.
 * The format is documented in docs/calibration.md. */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "dhpsf/dhpsf.h"
#include "numtext.h"
#include "init_scalar.h"

#define LINE_MAX_LEN 256

#define G real_get

/* Records what was rejected (when the caller asked) and returns the code. */
static dhpsf_err reject(dhpsf_problem *why, dhpsf_err code, const char *field, int index, const char *rule)
{
    if (why) { why->field = field; why->index = index; why->rule = rule; why->calib = 1; why->defaulted = 0; }
    return code;
}
#define BAD(code, field, index, rule) return reject(why, (code), (field), (index), (rule))

/* One θ/p table at the z samples: finite, strictly monotone in direction
 * dir (+1/-1, 0 = either), span below 180°, p in (0, 256]. fth/fp name the
 * arrays in a report. */
static dhpsf_err check_theta_p(const float *th, const float *p, int n, int *dir, const char *fth, const char *fp,
                               dhpsf_problem *why)
{
    int i, d;
    for (i = 0; i < n; i++) {
        if (!real_finite(th[i])) BAD(DHPSF_ERR_CAL_NONFINITE, fth, i, "finite");
        if (!real_finite(p[i])) BAD(DHPSF_ERR_CAL_NONFINITE, fp, i, "finite");
    }
    for (i = 0; i < n; i++) {
        if (!(G(p[i]) > 0 && G(p[i]) <= REAL(256))) BAD(DHPSF_ERR_CAL_RANGE, fp, i, "in (0, 256] px");
        if (G(th[i]) > REAL(3600) || G(th[i]) < -REAL(3600)) BAD(DHPSF_ERR_CAL_RANGE, fth, i, "in [-3600, 3600] deg");
    }
    d = real_order(th[1]) > real_order(th[0]) ? 1 : -1;
    if (*dir && d != *dir) BAD(DHPSF_ERR_CAL_MONOTONE, fth, 1, "monotone in the same direction as theta_deg");
    for (i = 1; i < n; i++) {
        dhpsf_order a = real_order(th[i - 1]), b = real_order(th[i]);
        if (!(d > 0 ? b > a : b < a)) BAD(DHPSF_ERR_CAL_MONOTONE, fth, i, "strictly monotone in z (unwrapped)");
    }
    {
        dhpsf_real span = G(th[n - 1]) - G(th[0]);
        if (span < 0) span = -span;
        if (!(span < REAL(180))) BAD(DHPSF_ERR_CAL_RANGE, fth, n - 1, "total span below 180 deg");
    }
    *dir = d;
    return DHPSF_OK;
}

static const char *const ch_theta[3] = { "theta_ch[0]", "theta_ch[1]", "theta_ch[2]" };
static const char *const ch_p[3] = { "p_ch[0]", "p_ch[1]", "p_ch[2]" };

/* Written on dhpsf_real (init_scalar.h): the fixed build validates at init without
 * floating point. */
dhpsf_err dhpsf_calib_check(const dhpsf_calib *cal, dhpsf_problem *why)
{
    int i, dir = 0;
    dhpsf_err e;
    static const struct { size_t off; const char *name; } scalars[] = {
        { offsetof(dhpsf_calib, sigma_px), "sigma_px" },
        { offsetof(dhpsf_calib, theta_min_deg), "theta_min_deg" },
        { offsetof(dhpsf_calib, theta_max_deg), "theta_max_deg" },
        { offsetof(dhpsf_calib, p_min_px), "p_min_px" },
        { offsetof(dhpsf_calib, p_max_px), "p_max_px" },
        { offsetof(dhpsf_calib, annulus_lo_px), "annulus_lo_px" },
        { offsetof(dhpsf_calib, annulus_hi_px), "annulus_hi_px" },
        { offsetof(dhpsf_calib, smooth_px), "smooth_px" },
        { offsetof(dhpsf_calib, wiener_snr), "wiener_snr" },
        { offsetof(dhpsf_calib, conf_min), "conf_min" },
    };
    if (why) { why->field = NULL; why->index = -1; why->rule = NULL; why->calib = 0; why->defaulted = 0; }
    if (!cal) BAD(DHPSF_ERR_ARG, "calib", -1, "not NULL");
    if (!cal->z_mm) BAD(DHPSF_ERR_ARG, "z_mm", -1, "not NULL");
    if (!cal->theta_deg) BAD(DHPSF_ERR_ARG, "theta_deg", -1, "not NULL");
    if (!cal->p_px) BAD(DHPSF_ERR_ARG, "p_px", -1, "not NULL");
    if (cal->n < 2 || cal->n > DHPSF_CAL_MAX_SAMPLES) BAD(DHPSF_ERR_CAL_RANGE, "n", -1, "in [2, 1024] samples");
    for (i = 0; i < cal->n; i++)
        if (!real_finite(cal->z_mm[i])) BAD(DHPSF_ERR_CAL_NONFINITE, "z_mm", i, "finite");
    for (i = 0; i < (int)(sizeof scalars / sizeof scalars[0]); i++) {
        float v;
        memcpy(&v, (const char *)cal + scalars[i].off, sizeof v);
        if (!real_finite(v)) BAD(DHPSF_ERR_CAL_NONFINITE, scalars[i].name, -1, "finite");
    }
    e = check_theta_p(cal->theta_deg, cal->p_px, cal->n, &dir, "theta_deg", "p_px", why);
    if (e) return e;
    for (i = 0; i < cal->n; i++)
        if (!(G(cal->z_mm[i]) > 0 && G(cal->z_mm[i]) <= REAL(1e6))) BAD(DHPSF_ERR_CAL_RANGE, "z_mm", i, "in (0, 1e6] mm");
    for (i = 1; i < cal->n; i++)
        if (!(real_order(cal->z_mm[i]) > real_order(cal->z_mm[i - 1])))
            BAD(DHPSF_ERR_CAL_MONOTONE, "z_mm", i, "strictly increasing");
    if (cal->channels != 0 && cal->channels != 1 && cal->channels != 3)
        BAD(DHPSF_ERR_CAL_RANGE, "channels", -1, "0, 1 or 3");
    if (cal->channels == 3)
        for (i = 0; i < 3; i++) {
            int d = dir;
            if (!cal->theta_ch[i]) BAD(DHPSF_ERR_ARG, ch_theta[i], -1, "not NULL when channels = 3");
            if (!cal->p_ch[i]) BAD(DHPSF_ERR_ARG, ch_p[i], -1, "not NULL when channels = 3");
            e = check_theta_p(cal->theta_ch[i], cal->p_ch[i], cal->n, &d, ch_theta[i], ch_p[i], why);
            if (e) return e;
        }
    if (!(G(cal->sigma_px) > 0 && G(cal->sigma_px) <= REAL(64))) BAD(DHPSF_ERR_CAL_RANGE, "sigma_px", -1, "in (0, 64] px");
    {
        dhpsf_real lo = G(dir > 0 ? cal->theta_deg[0] : cal->theta_deg[cal->n - 1]);
        dhpsf_real hi = G(dir > 0 ? cal->theta_deg[cal->n - 1] : cal->theta_deg[0]);
        if (!(G(cal->theta_min_deg) < G(cal->theta_max_deg)))
            BAD(DHPSF_ERR_CAL_RANGE, "theta_max_deg", -1, "above theta_min_deg");
        if (G(cal->theta_min_deg) < lo - REAL(1e-3))
            BAD(DHPSF_ERR_CAL_RANGE, "theta_min_deg", -1, "inside the table's theta range");
        if (G(cal->theta_max_deg) > hi + REAL(1e-3))
            BAD(DHPSF_ERR_CAL_RANGE, "theta_max_deg", -1, "inside the table's theta range");
    }
    if (!(G(cal->p_min_px) > 0)) BAD(DHPSF_ERR_CAL_RANGE, "p_min_px", -1, "above 0 px");
    if (!(G(cal->p_min_px) <= G(cal->p_max_px))) BAD(DHPSF_ERR_CAL_RANGE, "p_max_px", -1, "at least p_min_px");
    /* the p range sets the cepstrum's annulus: one that leaves out the
     * table's own lobe separations would find no pair anywhere */
    for (i = 0; i < cal->n; i++) {
        if (G(cal->p_px[i]) < G(cal->p_min_px) - REAL(1e-3))
            BAD(DHPSF_ERR_CAL_RANGE, "p_min_px", i, "at most every p_px of the table");
        if (G(cal->p_px[i]) > G(cal->p_max_px) + REAL(1e-3))
            BAD(DHPSF_ERR_CAL_RANGE, "p_max_px", i, "at least every p_px of the table");
    }
    if (!(G(cal->p_max_px) <= REAL(256))) BAD(DHPSF_ERR_CAL_RANGE, "p_max_px", -1, "at most 256 px");
    if (cal->tile != 0 && (cal->tile < 32 || cal->tile > 1024 || (cal->tile & (cal->tile - 1))))
        BAD(DHPSF_ERR_CAL_RANGE, "tile", -1, "0 or a power of two in [32, 1024]");
    if (cal->q < 0 || cal->q > 8) BAD(DHPSF_ERR_CAL_RANGE, "q", -1, "in [0, 8]");
    if (G(cal->annulus_lo_px) < 0) BAD(DHPSF_ERR_CAL_RANGE, "annulus_lo_px", -1, "at least 0 px");
    if (G(cal->annulus_hi_px) < 0 || G(cal->annulus_hi_px) > REAL(256))
        BAD(DHPSF_ERR_CAL_RANGE, "annulus_hi_px", -1, "in [0, 256] px");
    if (G(cal->annulus_hi_px) > 0 && G(cal->annulus_lo_px) >= G(cal->annulus_hi_px))
        BAD(DHPSF_ERR_CAL_RANGE, "annulus_lo_px", -1, "below annulus_hi_px");
    /* a lower annulus bound alone would be dropped by the writer, and a
     * suggested annulus must start above zero to be usable */
    if (real_is_zero(cal->annulus_hi_px) && !real_is_zero(cal->annulus_lo_px))
        BAD(DHPSF_ERR_CAL_RANGE, "annulus_hi_px", -1, "given whenever annulus_lo_px is");
    if (!real_is_zero(cal->annulus_hi_px) && !(G(cal->annulus_lo_px) > 0))
        BAD(DHPSF_ERR_CAL_RANGE, "annulus_lo_px", -1, "above 0 px whenever annulus_hi_px is given");
    if (G(cal->wiener_snr) != 0 && G(cal->wiener_snr) < REAL(1))
        BAD(DHPSF_ERR_CAL_RANGE, "wiener_snr", -1, "0 or in [1, 1e6]");
    /* per-colour tables: the depth table is the green one, bit for bit */
    if (cal->channels == 3 && memcmp(cal->theta_deg, cal->theta_ch[1], sizeof(float) * (size_t)cal->n) != 0)
        BAD(DHPSF_ERR_CAL_RANGE, "theta_ch[1]", -1, "equal to theta_deg (the depth table is green's)");
    if (cal->channels == 3 && memcmp(cal->p_px, cal->p_ch[1], sizeof(float) * (size_t)cal->n) != 0)
        BAD(DHPSF_ERR_CAL_RANGE, "p_ch[1]", -1, "equal to p_px (the depth table is green's)");
    if (G(cal->smooth_px) < 0 || G(cal->smooth_px) > REAL(64)) BAD(DHPSF_ERR_CAL_RANGE, "smooth_px", -1, "in [0, 64] px");
    if (G(cal->wiener_snr) < 0 || G(cal->wiener_snr) > REAL(1e6))
        BAD(DHPSF_ERR_CAL_RANGE, "wiener_snr", -1, "0 or in [1, 1e6]");
    if (G(cal->conf_min) < 0 || G(cal->conf_min) > REAL(1e6)) BAD(DHPSF_ERR_CAL_RANGE, "conf_min", -1, "in [0, 1e6]");
    return DHPSF_OK;
}

dhpsf_err dhpsf_calib_validate(const dhpsf_calib *cal) { return dhpsf_calib_check(cal, NULL); }

/* ------------------------------------------------------------- parsing */

typedef struct {
    const char *p, *end;
    int line;
    char buf[LINE_MAX_LEN + 1];
} reader;

/* Next non-empty, non-comment line into r->buf (trimmed). 1 = got one,
 * 0 = end of text, -1 = line too long or contains a NUL. */
static int next_line(reader *r)
{
    while (r->p < r->end) {
        const char *s = r->p, *e;
        size_t len;
        while (r->p < r->end && *r->p != '\n') r->p++;
        e = r->p;
        if (r->p < r->end) r->p++;
        r->line++;
        if (memchr(s, '\0', (size_t)(e - s))) return -1;
        while (s < e && (*s == ' ' || *s == '\t' || *s == '\r')) s++;
        while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r')) e--;
        if (s == e || *s == '#') continue;
        len = (size_t)(e - s);
        if (len > LINE_MAX_LEN) return -1;
        memcpy(r->buf, s, len);
        r->buf[len] = '\0';
        return 1;
    }
    return 0;
}

/* Splits buf in place into at most max words; returns the count. */
static int split(char *buf, char **w, int max)
{
    int n = 0;
    char *s = buf;
    while (*s) {
        while (*s == ' ' || *s == '\t') *s++ = '\0';
        if (!*s) break;
        if (n == max) return max + 1;
        w[n++] = s;
        while (*s && *s != ' ' && *s != '\t') s++;
    }
    return n;
}

/* 0 ok, DHPSF_ERR_CAL_SYNTAX if not a number, _NONFINITE for nan/inf. */
static int num(const char *s, float *out)
{
    double v;
    const char *c;
    for (c = s; *c; c++)
        if (!((*c >= '0' && *c <= '9') || *c == '.' || *c == '-' || *c == '+' || *c == 'e' || *c == 'E')) {
            if (*c == 'n' || *c == 'N' || *c == 'i' || *c == 'I') return DHPSF_ERR_CAL_NONFINITE;
            return DHPSF_ERR_CAL_SYNTAX;
        }
    if (dhpsf_parse_double(s, &v)) return DHPSF_ERR_CAL_SYNTAX;
    if (!(v == v) || v > 3.0e38 || v < -3.0e38) return DHPSF_ERR_CAL_NONFINITE;
    *out = (float)v;
    return 0;
}

static int inum(const char *s, long lo, long hi, int *out)
{
    long v;
    const char *c = s;
    if (*c == '-' || *c == '+') c++;
    if (!*c) return DHPSF_ERR_CAL_SYNTAX;
    for (; *c; c++) if (*c < '0' || *c > '9') return DHPSF_ERR_CAL_SYNTAX;
    if (strlen(s) > 9) return DHPSF_ERR_CAL_RANGE;
    if (dhpsf_parse_long(s, &v)) return DHPSF_ERR_CAL_SYNTAX;
    if (v < lo || v > hi) return DHPSF_ERR_CAL_RANGE;
    *out = (int)v;
    return 0;
}

#define FAIL(code) do { rc = (code); goto fail; } while (0)
#define TRY(expr) do { int t_ = (expr); if (t_) FAIL(t_); } while (0)

/* One bit per header key ("suggest X" one per X); 0 for anything else. */
static unsigned key_bit(char **w, int nw)
{
    static const char *const keys[] = { "channels", "units", "sigma_px", "theta_range", "p_range", "samples" };
    static const char *const sugg[] = { "tile", "q", "annulus", "smooth", "wiener_snr", "conf_min" };
    unsigned i;
    if (nw >= 2 && strcmp(w[0], "suggest") == 0) {
        for (i = 0; i < sizeof sugg / sizeof sugg[0]; i++)
            if (strcmp(w[1], sugg[i]) == 0) return 1u << (8 + i);
        return 0;
    }
    for (i = 0; i < sizeof keys / sizeof keys[0]; i++)
        if (nw >= 1 && strcmp(w[0], keys[i]) == 0) return 1u << i;
    return 0;
}

dhpsf_err dhpsf_calib_parse(const char *text, size_t len, dhpsf_calib_buf *buf, int *line_out)
{
    reader r;
    char *w[8];
    int nw, got, rc = DHPSF_OK, n = -1, rows = 0, have_sigma = 0, have_trange = 0, have_prange = 0;
    int chans = 1;
    int version;
    unsigned seen = 0, key;
    dhpsf_calib *c;
    if (line_out) *line_out = 0;
    if (!text || !buf) return DHPSF_ERR_ARG;
    memset(buf, 0, sizeof *buf);
    c = &buf->cal;
    r.p = text; r.end = text + len; r.line = 0;

    got = next_line(&r);
    if (got < 0) FAIL(DHPSF_ERR_CAL_SYNTAX);
    if (got == 0) FAIL(DHPSF_ERR_CAL_VERSION);
    nw = split(r.buf, w, 8);
    if (nw != 2 || strcmp(w[0], "dhpsf-calibration") != 0) FAIL(DHPSF_ERR_CAL_VERSION);
    if (inum(w[1], 0, 1000000, &version) || version != DHPSF_CAL_VERSION) FAIL(DHPSF_ERR_CAL_VERSION);

    for (;;) {
        got = next_line(&r);
        if (got < 0) FAIL(DHPSF_ERR_CAL_SYNTAX);
        if (got == 0) FAIL(DHPSF_ERR_CAL_TRUNCATED);
        nw = split(r.buf, w, 8);
        if (nw > 8) FAIL(DHPSF_ERR_CAL_SYNTAX);
        if (n >= 0 && rows < n) {          /* inside the sample block */
            float z, t, p;
            if (nw == 1 && strcmp(w[0], "end") == 0) FAIL(DHPSF_ERR_CAL_TRUNCATED);
            if (nw != (chans == 3 ? 7 : 3)) FAIL(DHPSF_ERR_CAL_SYNTAX);
            TRY(num(w[0], &z));
            buf->z_mm[rows] = z;
            if (chans == 3) {
                int ch;
                for (ch = 0; ch < 3; ch++) {
                    TRY(num(w[1 + 2 * ch], &t)); TRY(num(w[2 + 2 * ch], &p));
                    buf->theta_ch[ch][rows] = t; buf->p_ch[ch][rows] = p;
                }
                /* the depth table is the green channel's */
                buf->theta_deg[rows] = buf->theta_ch[1][rows];
                buf->p_px[rows] = buf->p_ch[1][rows];
            } else {
                TRY(num(w[1], &t)); TRY(num(w[2], &p));
                buf->theta_deg[rows] = t; buf->p_px[rows] = p;
            }
            rows++;
            continue;
        }
        if (nw == 1 && strcmp(w[0], "end") == 0) {
            if (n < 0) FAIL(DHPSF_ERR_CAL_TRUNCATED);
            break;
        }
        if (n >= 0) FAIL(DHPSF_ERR_CAL_SYNTAX);   /* only "end" may follow the samples */
        /* each key at most once (docs/calibration.md): a second value would
         * silently win */
        key = key_bit(w, nw);
        if (key & seen) FAIL(DHPSF_ERR_CAL_SYNTAX);
        seen |= key;
        if (strcmp(w[0], "channels") == 0 && nw == 2) {
            TRY(inum(w[1], 0, 1000, &chans));
            if (chans != 1 && chans != 3) FAIL(DHPSF_ERR_CAL_RANGE);
        } else if (strcmp(w[0], "units") == 0) {
            if (nw != 4 || strcmp(w[1], "z_mm") || strcmp(w[2], "theta_deg") || strcmp(w[3], "p_px"))
                FAIL(DHPSF_ERR_CAL_SYNTAX);
        } else if (strcmp(w[0], "sigma_px") == 0 && nw == 2) {
            TRY(num(w[1], &c->sigma_px)); have_sigma = 1;
        } else if (strcmp(w[0], "theta_range") == 0 && nw == 3) {
            TRY(num(w[1], &c->theta_min_deg)); TRY(num(w[2], &c->theta_max_deg)); have_trange = 1;
        } else if (strcmp(w[0], "p_range") == 0 && nw == 3) {
            TRY(num(w[1], &c->p_min_px)); TRY(num(w[2], &c->p_max_px)); have_prange = 1;
        } else if (strcmp(w[0], "suggest") == 0 && nw >= 3) {
            if (strcmp(w[1], "tile") == 0 && nw == 3) TRY(inum(w[2], 0, 1024, &c->tile));
            else if (strcmp(w[1], "q") == 0 && nw == 3) TRY(inum(w[2], 0, 8, &c->q));
            else if (strcmp(w[1], "annulus") == 0 && nw == 4) {
                TRY(num(w[2], &c->annulus_lo_px)); TRY(num(w[3], &c->annulus_hi_px));
            } else if (strcmp(w[1], "smooth") == 0 && nw == 3) TRY(num(w[2], &c->smooth_px));
            else if (strcmp(w[1], "wiener_snr") == 0 && nw == 3) TRY(num(w[2], &c->wiener_snr));
            else if (strcmp(w[1], "conf_min") == 0 && nw == 3) TRY(num(w[2], &c->conf_min));
            else FAIL(DHPSF_ERR_CAL_SYNTAX);
        } else if (strcmp(w[0], "samples") == 0 && nw == 2) {
            TRY(inum(w[1], 0, 1000000000L, &n));
            if (n < 2 || n > DHPSF_CAL_MAX_SAMPLES) FAIL(DHPSF_ERR_CAL_RANGE);
        } else {
            FAIL(DHPSF_ERR_CAL_SYNTAX);
        }
    }
    if (next_line(&r) != 0) { FAIL(DHPSF_ERR_CAL_SYNTAX); }   /* text after "end" */
    r.line = 0;   /* what follows is not tied to one line */
    if (!have_sigma || !have_trange || !have_prange) FAIL(DHPSF_ERR_CAL_TRUNCATED);
    c->n = n;
    c->z_mm = buf->z_mm; c->theta_deg = buf->theta_deg; c->p_px = buf->p_px;
    c->channels = chans;
    if (chans == 3) {
        int ch;
        for (ch = 0; ch < 3; ch++) { c->theta_ch[ch] = buf->theta_ch[ch]; c->p_ch[ch] = buf->p_ch[ch]; }
    }
    rc = dhpsf_calib_validate(c);
    if (rc) goto fail;
    return DHPSF_OK;
fail:
    if (line_out) *line_out = r.line;
    memset(&buf->cal, 0, sizeof buf->cal);
    return (dhpsf_err)rc;
}

/* ------------------------------------------------------------- writing */

typedef struct { char *out; size_t cap, len; int overflow; } writer;

/* Counts every byte even past cap, so the caller can learn the size. */
static void put(writer *w, const char *s)
{
    size_t l = strlen(s);
    if (!w->out || w->overflow || w->len + l + 1 > w->cap) {
        if (w->out) w->overflow = 1;
        w->len += l;
        return;
    }
    memcpy(w->out + w->len, s, l + 1);
    w->len += l;
}
static void putf(writer *w, float v)
{
    char b[40];
    dhpsf_fmt_float(b, sizeof b, v);
    put(w, b);
}
static void puti(writer *w, long v)
{
    char b[24];
    dhpsf_fmt_int(b, sizeof b, v);
    put(w, b);
}

/* A suggestion is written unless it is +0 ("none"): a valid one is >= 0,
 * so this is v > 0 or a negative zero, which then reads back bit for bit. */
static int suggested(float v)
{
    unsigned char b[sizeof v], i, any = 0;
    memcpy(b, &v, sizeof v);
    for (i = 0; i < sizeof v; i++) any |= b[i];
    return any != 0;
}

int dhpsf_calib_format(const dhpsf_calib *cal, char *out, size_t cap)
{
    writer w;
    int i, rc;
    if (out && cap == 0) return DHPSF_ERR_SIZE;
    rc = dhpsf_calib_validate(cal);
    if (rc) return rc;
    w.out = out; w.cap = cap; w.len = 0; w.overflow = 0;
    if (out) out[0] = '\0';
    put(&w, "dhpsf-calibration 1\n");
    put(&w, "# double-helix PSF calibration: theta(z), p(z) of the lobe pair\n");
    put(&w, "units z_mm theta_deg p_px\n");
    if (cal->channels == 3) put(&w, "channels 3\n");
    put(&w, "sigma_px "); putf(&w, cal->sigma_px); put(&w, "\n");
    put(&w, "theta_range "); putf(&w, cal->theta_min_deg); put(&w, " "); putf(&w, cal->theta_max_deg); put(&w, "\n");
    put(&w, "p_range "); putf(&w, cal->p_min_px); put(&w, " "); putf(&w, cal->p_max_px); put(&w, "\n");
    if (cal->tile) { put(&w, "suggest tile "); puti(&w, cal->tile); put(&w, "\n"); }
    if (cal->q) { put(&w, "suggest q "); puti(&w, cal->q); put(&w, "\n"); }
    if (suggested(cal->annulus_hi_px) || suggested(cal->annulus_lo_px)) {
        put(&w, "suggest annulus "); putf(&w, cal->annulus_lo_px); put(&w, " "); putf(&w, cal->annulus_hi_px); put(&w, "\n");
    }
    if (suggested(cal->smooth_px)) { put(&w, "suggest smooth "); putf(&w, cal->smooth_px); put(&w, "\n"); }
    if (suggested(cal->wiener_snr)) { put(&w, "suggest wiener_snr "); putf(&w, cal->wiener_snr); put(&w, "\n"); }
    if (suggested(cal->conf_min)) { put(&w, "suggest conf_min "); putf(&w, cal->conf_min); put(&w, "\n"); }
    put(&w, "samples "); puti(&w, cal->n); put(&w, "\n");
    for (i = 0; i < cal->n; i++) {
        putf(&w, cal->z_mm[i]);
        if (cal->channels == 3) {
            int ch;
            for (ch = 0; ch < 3; ch++) {
                put(&w, " "); putf(&w, cal->theta_ch[ch][i]); put(&w, " "); putf(&w, cal->p_ch[ch][i]);
            }
        } else {
            put(&w, " "); putf(&w, cal->theta_deg[i]); put(&w, " "); putf(&w, cal->p_px[i]);
        }
        put(&w, "\n");
    }
    put(&w, "end\n");
    if (w.overflow) return DHPSF_ERR_SIZE;
    return (int)w.len;
}

/* ------------------------------------------------------------- lookup */

float dhpsf_calib_z(const dhpsf_calib *cal, float theta_deg, float *p_out)
{
    const float nan = NAN;
    int lo, hi, n, inc;
    float t, f;
    if (p_out) *p_out = nan;
    if (!cal || cal->n < 2 || !(theta_deg == theta_deg)) return nan;
    /* the one unwrapped θ + k·180 inside the calibrated range (span < 180) */
    t = theta_deg + 180.0f * floorf((cal->theta_min_deg - theta_deg) / 180.0f);
    if (t < cal->theta_min_deg) t += 180.0f;
    if (t > cal->theta_max_deg) return nan;
    n = cal->n;
    inc = cal->theta_deg[n - 1] > cal->theta_deg[0];
    lo = 0; hi = n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if ((cal->theta_deg[mid] <= t) == (inc != 0)) lo = mid; else hi = mid;
    }
    f = (t - cal->theta_deg[lo]) / (cal->theta_deg[hi] - cal->theta_deg[lo]);
    if (f < 0.0f) f = 0.0f;
    if (f > 1.0f) f = 1.0f;
    if (p_out) *p_out = cal->p_px[lo] + f * (cal->p_px[hi] - cal->p_px[lo]);
    return cal->z_mm[lo] + f * (cal->z_mm[hi] - cal->z_mm[lo]);
}

dhpsf_err dhpsf_calib_at_z(const dhpsf_calib *cal, int channel, float z_mm, float *theta_out, float *p_out)
{
    const float *th, *p;
    int lo = 0, hi;
    float f;
    if (!cal || cal->n < 2 || !(z_mm >= cal->z_mm[0] && z_mm <= cal->z_mm[cal->n - 1])) return DHPSF_ERR_ARG;
    if (channel < 0 || channel > 2) return DHPSF_ERR_ARG;
    th = cal->channels == 3 ? cal->theta_ch[channel] : cal->theta_deg;
    p = cal->channels == 3 ? cal->p_ch[channel] : cal->p_px;
    hi = cal->n - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (cal->z_mm[mid] <= z_mm) lo = mid; else hi = mid;
    }
    f = (z_mm - cal->z_mm[lo]) / (cal->z_mm[hi] - cal->z_mm[lo]);
    if (theta_out) *theta_out = th[lo] + f * (th[hi] - th[lo]);
    if (p_out) *p_out = p[lo] + f * (p[hi] - p[lo]);
    return DHPSF_OK;
}
