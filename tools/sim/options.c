/* The subcommands' option tables, the PSF model's options, wavelengths. */
#include "sim.h"

void opt_add(opt_table *t, const char *name, opt_type type, void *ptr, double lo, double hi)
{
    if (t->n >= MAX_OPTS)
        die("internal: too many options");
    opt_def *d = &t->d[t->n++];
    d->name = name;
    d->type = type;
    d->ptr = ptr;
    d->lo = lo;
    d->hi = hi;
    d->set = 0;
}

int opt_was_set(const opt_table *t, const char *name)
{
    for (int i = 0; i < t->n; i++)
        if (strcmp(t->d[i].name, name) == 0)
            return t->d[i].set;
    return 0;
}

static void opt_value(opt_def *d, const char *v)
{
    switch (d->type) {
    case OPT_STR:
        if (!*v)
            die("--%s: empty value", d->name);
        *(const char **)d->ptr = v;
        break;
    case OPT_INT:
        if (tool_parse_int(v, (long)d->lo, (long)d->hi, (long *)d->ptr) != 0)
            die("--%s: expected an integer in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        break;
    case OPT_I32: {
        long v2;
        if (tool_parse_int(v, (long)d->lo, (long)d->hi, &v2) != 0)
            die("--%s: expected an integer in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        *(int *)d->ptr = (int)v2;
        break;
    }
    case OPT_FLAG:
        break;
    case OPT_DBL:
        if (tool_parse_float(v, d->lo, d->hi, (double *)d->ptr) != 0)
            die("--%s: expected a number in [%g, %g], got '%s'", d->name, d->lo, d->hi, v);
        break;
    case OPT_WXH: {
        long *wh = d->ptr;
        char buf[64];
        const char *x = strchr(v, 'x');
        if (!x) {
            if (tool_parse_int(v, (long)d->lo, (long)d->hi, &wh[0]) != 0)
                die("--%s: expected N or WxH with sides in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
            wh[1] = wh[0];
            break;
        }
        size_t n = (size_t)(x - v);
        if (n == 0 || n >= sizeof buf)
            die("--%s: expected N or WxH, got '%s'", d->name, v);
        memcpy(buf, v, n);
        buf[n] = 0;
        if (tool_parse_int(buf, (long)d->lo, (long)d->hi, &wh[0]) != 0 ||
            tool_parse_int(x + 1, (long)d->lo, (long)d->hi, &wh[1]) != 0)
            die("--%s: expected N or WxH with sides in [%.0f, %.0f], got '%s'", d->name, d->lo, d->hi, v);
        break;
    }
    }
}

/* Parses argv[first..argc) as "--name value" / "--name=value"; positional
 * arguments go to pos (up to maxpos). Anything else is a fatal error. */
int opt_parse(opt_table *t, int argc, char **argv, int first, const char **pos, int maxpos)
{
    int npos = 0;
    for (int i = first; i < argc; i++) {
        const char *a = argv[i];
        if (strncmp(a, "--", 2) != 0 || a[2] == 0) {
            if (npos >= maxpos)
                die("%s: unexpected argument '%s' (see %s --help)", t->cmd, a, PROG);
            pos[npos++] = a;
            continue;
        }
        const char *name = a + 2, *eq = strchr(name, '=');
        size_t len = eq ? (size_t)(eq - name) : strlen(name);
        opt_def *d = NULL;
        for (int k = 0; k < t->n; k++)
            if (strlen(t->d[k].name) == len && strncmp(t->d[k].name, name, len) == 0)
                d = &t->d[k];
        if (!d)
            die("%s: unknown option '%.*s' (see %s --help)", t->cmd, (int)(len + 2), a, PROG);
        const char *v = NULL;
        if (d->type == OPT_FLAG) {
            if (eq)
                die("--%s takes no value", d->name);
            *(int *)d->ptr = 1;
            d->set = 1;
            continue;
        }
        if (eq)
            v = eq + 1;
        else if (i + 1 < argc)
            v = argv[++i];
        else
            die("--%s: missing value", d->name);
        opt_value(d, v);
        d->set = 1;
    }
    return npos;
}

/* The PSF model's options; `design` says whether the element's design
 * parameters belong to this command (design, or stack/scene without --cgh). */
void opt_add_psf(opt_table *t, psf_model *m)
{
    optics_params *op = &m->op;
    opt_add(t, "psf", OPT_STR, &m->kind_name, 0, 0);
    opt_add(t, "cgh", OPT_STR, &m->cgh_path, 0, 0);
    opt_add(t, "lambda-design", OPT_DBL, &op->lambda_nm, 200.0, 3000.0);
    opt_add(t, "fnum", OPT_DBL, &op->fnum, 0.5, 100.0);
    opt_add(t, "focal", OPT_DBL, &op->focal_mm, 0.1, 1e5);
    opt_add(t, "pixel", OPT_DBL, &op->pixel_um, 0.05, 100.0);
    opt_add(t, "z-focus", OPT_DBL, &op->z0_mm, 1.0, 1e7);
    opt_add(t, "range-near", OPT_DBL, &op->znear_mm, 1.0, 1e7);
    opt_add(t, "range-far", OPT_DBL, &op->zfar_mm, 1.0, 1e7);
    opt_add(t, "nfft", OPT_I32, &op->nfft, 64, 2048);
    opt_add(t, "gs-planes", OPT_I32, &op->planes, 1, 64);
    opt_add(t, "gs-iters", OPT_I32, &op->iters, 0, 10000);
    opt_add(t, "gs-window", OPT_DBL, &op->window, 1e-4, 0.99);
    opt_add(t, "gs-push", OPT_DBL, &op->push, 0.0, 1.0);
    opt_add(t, "waist", OPT_DBL, &op->waist, 0.0, 3.0);
    opt_add(t, "rotation", OPT_DBL, &op->rotation_deg, 1.0, 359.0);
    opt_add(t, "theta-mid", OPT_DBL, &op->theta_mid_deg, -360.0, 360.0);
    opt_add(t, "oversize", OPT_DBL, &op->oversize, 1.0, 1.5);
    opt_add(t, "psf-za", OPT_DBL, &m->za, 1.0, 1e6);
    opt_add(t, "psf-zb", OPT_DBL, &m->zb, 1.0, 1e6);
    opt_add(t, "psf-tha", OPT_DBL, &m->tha, -1e4, 1e4);
    opt_add(t, "psf-thb", OPT_DBL, &m->thb, -1e4, 1e4);
    opt_add(t, "psf-zref", OPT_DBL, &m->zref, 1.0, 1e6);
    opt_add(t, "psf-p0", OPT_DBL, &m->p0, 0.0, 200.0);
    opt_add(t, "psf-dpdz", OPT_DBL, &m->dpdz, -10.0, 10.0);
    opt_add(t, "psf-sigma", OPT_DBL, &m->sigma, 0.2, 30.0);
}

static const char *const design_opts[] = {
    "lambda-design", "fnum",     "focal",     "pixel",   "z-focus", "range-near", "range-far", "nfft",
    "gs-planes",     "gs-iters", "gs-window", "gs-push", "waist",   "rotation",   "theta-mid", "oversize"};
static const char *const twolobe_opts[] = {"psf-za",   "psf-zb", "psf-tha",  "psf-thb",
                                           "psf-zref", "psf-p0", "psf-dpdz", "psf-sigma"};

void psf_check(const opt_table *t, psf_model *m)
{
    size_t i;
    if (strcmp(m->kind_name, "optics") == 0)
        m->kind = PSF_OPTICS;
    else if (strcmp(m->kind_name, "twolobe") == 0)
        m->kind = PSF_TWO_LOBE;
    else
        die("--psf: expected optics or twolobe, got '%s'", m->kind_name);
    if (m->kind == PSF_TWO_LOBE) {
        if (m->za == m->zb)
            die("--psf-za and --psf-zb must differ");
        for (i = 0; i < sizeof design_opts / sizeof *design_opts; i++)
            if (opt_was_set(t, design_opts[i]))
                die("--%s describes the optics model; it has no effect with --psf twolobe", design_opts[i]);
        if (opt_was_set(t, "cgh"))
            die("--cgh belongs to the optics model; drop it with --psf twolobe");
        return;
    }
    for (i = 0; i < sizeof twolobe_opts / sizeof *twolobe_opts; i++)
        if (opt_was_set(t, twolobe_opts[i]))
            die("--%s belongs to the two-lobe model: add --psf twolobe", twolobe_opts[i]);
    if (m->cgh_path) {
        for (i = 0; i < sizeof design_opts / sizeof *design_opts; i++)
            if (opt_was_set(t, design_opts[i]))
                die("--%s: the element given by --cgh fixes the optics (its .txt); design another with "
                    "'dhpsf-sim design'",
                    design_opts[i]);
        return;
    }
    if (!(m->op.znear_mm < m->op.zfar_mm))
        die("--range-near (%g) must be below --range-far (%g)", m->op.znear_mm, m->op.zfar_mm);
    if (m->op.nfft & (m->op.nfft - 1))
        die("--nfft: expected a power of two, got %d", m->op.nfft);
}
/* ----------------------------------------------------------- wavelengths */

const char *const channel_names[3] = {"R", "G", "B"};

/* "625,540,465" → three wavelengths in nm. */
void parse_wavelengths(const char *s, double out[3])
{
    char buf[128];
    if (strlen(s) >= sizeof buf)
        die("--wavelengths: expected R,G,B in nm, got '%s'", s);
    strcpy(buf, s);
    char *a = buf, *b = strchr(a, ','), *c = b ? strchr(b + 1, ',') : NULL;
    if (!b || !c)
        die("--wavelengths: expected R,G,B in nm, got '%s'", s);
    *b++ = 0;
    *c++ = 0;
    if (tool_parse_float(a, 200, 3000, &out[0]) || tool_parse_float(b, 200, 3000, &out[1]) ||
        tool_parse_float(c, 200, 3000, &out[2]))
        die("--wavelengths: expected three wavelengths in 200..3000 nm, got '%s'", s);
}

int channel_index(const char *s)
{
    for (int c = 0; c < 3; c++)
        if (strcmp(s, channel_names[c]) == 0)
            return c;
    die("--channel: expected R, G or B, got '%s'", s);
    return -1;
}
