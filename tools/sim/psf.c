/* The PSF model: the designed element's Fourier optics, or two Gaussian lobes. */
#include "sim.h"

void psf_model_default(psf_model *m)
{
    memset(m, 0, sizeof *m);
    m->kind = PSF_OPTICS;
    m->kind_name = "optics";
    m->za = 950.0;
    m->zb = 1050.0;
    m->tha = 5.0;
    m->thb = 175.0;
    m->zref = 1000.0;
    m->p0 = 7.0;
    m->dpdz = 0.5 / 50.0;
    m->sigma = 1.3;
    optics_defaults(&m->op);
}

void design_progress(long done, long total)
{
    progress("CGH design", done, total);
}

/* The element (loaded or designed) and the pupils at wavelength lambda_nm. */
void psf_prepare(psf_model *m, double lambda_nm)
{
    char err[1024];
    if (m->kind != PSF_OPTICS)
        return;
    if (!m->have_cgh) {
        if (m->cgh_path) {
            if (cgh_load(&m->cgh, m->cgh_path, err, sizeof err) != 0)
                die("%s", err);
            m->op = m->cgh.op;
        } else {
            cgh_report rep;
            if (cgh_design(&m->cgh, &m->op, design_progress, &rep, err, sizeof err) != 0)
                die("%s", err);
            m->op = m->cgh.op;
        }
        m->have_cgh = 1;
        m->buf = xmalloc(sizeof(double) * (size_t)m->cgh.n * m->cgh.n);
    }
    if (!(lambda_nm > 0))
        lambda_nm = m->op.lambda_nm;
    m->lambda_nm = lambda_nm;
    if (m->pupil_lambda == lambda_nm)
        return;
    if (m->pupil_lambda > 0) {
        pupil_free(&m->pupil);
        pupil_free(&m->clear);
    }
    if (pupil_init(&m->pupil, &m->op, &m->cgh, m->cgh.n, lambda_nm, err, sizeof err) != 0 ||
        pupil_init(&m->clear, &m->op, NULL, m->cgh.n, lambda_nm, err, sizeof err) != 0)
        die("%s", err);
    m->pupil_lambda = lambda_nm;
}

void psf_release(psf_model *m)
{
    if (m->pupil_lambda > 0) {
        pupil_free(&m->pupil);
        pupil_free(&m->clear);
    }
    if (m->have_cgh)
        cgh_free(&m->cgh);
    free(m->buf);
    m->buf = NULL;
    m->have_cgh = 0;
    m->pupil_lambda = 0;
}

/* Unwrapped θ (degrees) and p (px) at z of the two-lobe model. */
static void twolobe_geometry(const psf_model *m, double z, double *theta, double *p)
{
    *theta = m->tha + (m->thb - m->tha) * (z - m->za) / (m->zb - m->za);
    *p = m->p0 + m->dpdz * (z - m->zref);
}

/* θ wrapped into [0, 180) and p, as a camera would measure them (the optics
 * model: from the brightest lobe of the rendered PSF). */
void psf_geometry(psf_model *m, double z, double *theta, double *p)
{
    double t;
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        pupil_psf(&m->pupil, z, 0.0, 0.0, m->buf);
        psf_lobes(m->buf, m->cgh.n, 0.25 * m->cgh.n, theta, p);
        return;
    }
    twolobe_geometry(m, z, &t, p);
    t = fmod(t, 180.0);
    if (t < 0.0)
        t += 180.0;
    if (t >= 180.0)
        t = 0.0;
    *theta = t;
}

/* Radius (px) of a square kernel that holds the PSF for every z in [zlo, zhi]. */
int psf_support(psf_model *m, double zlo, double zhi)
{
    if (m->kind == PSF_OPTICS) { /* the whole computed field: side lobes and all */
        psf_prepare(m, m->lambda_nm);
        (void)zlo;
        (void)zhi;
        return m->cgh.n / 2 - 1;
    }
    double t, pa, pb;
    twolobe_geometry(m, zlo, &t, &pa);
    twolobe_geometry(m, zhi, &t, &pb);
    double pmax = fabs(pa) > fabs(pb) ? fabs(pa) : fabs(pb); /* p is linear in z */
    return (int)ceil(pmax + 4.0 * m->sigma) + 1;
}

/* Adds weight·(a Gaussian of sd sigma centred at (cx, cy), sampled at pixel
 * centres and normalised to sum 1 over the w×h grid) to out. Separable, so the
 * normalisation is exact for any sub-pixel position. */
static void add_gaussian(float *out, int w, int h, double cx, double cy, double sigma, double weight, double *gx,
                         double *gy)
{
    double sx = 0.0, sy = 0.0, k = -0.5 / (sigma * sigma);
    for (int i = 0; i < w; i++) {
        double d = i - cx;
        gx[i] = exp(k * d * d);
        sx += gx[i];
    }
    for (int j = 0; j < h; j++) {
        double d = j - cy;
        gy[j] = exp(k * d * d);
        sy += gy[j];
    }
    if (!(sx > 0.0) || !(sy > 0.0))
        return; /* entirely off the grid */
    double s = weight / (sx * sy);
    for (int j = 0; j < h; j++) {
        double a = gy[j] * s;
        if (a < 1e-12)
            continue;
        for (int i = 0; i < w; i++)
            out[(size_t)j * w + i] += (float)(a * gx[i]);
    }
}

/* A centred nfft² PSF into the w×h grid with its centre at (cx, cy) =
 * (ix + fx, iy + fy) where the sub-pixel part was rendered by the pupil. */
static void place_psf(const double *psf, int n, int ix, int iy, float *out, int w, int h)
{
    for (int y = 0; y < h; y++) {
        int sy = y - iy + n / 2;
        if (sy < 0 || sy >= n)
            continue;
        for (int x = 0; x < w; x++) {
            int sx = x - ix + n / 2;
            if (sx >= 0 && sx < n)
                out[(size_t)y * w + x] = (float)psf[(size_t)sy * n + sx];
        }
    }
}

/* The PSF of a point at depth z whose image centre is (cx, cy), rendered into
 * the w×h grid (overwritten). The two-lobe kernel sums to 1; the optics one
 * holds what of the PSF falls on the grid (1 in the whole nfft² field). */
void psf_render(psf_model *m, double z, double cx, double cy, float *out, int w, int h)
{
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        int ix = (int)floor(cx + 0.5), iy = (int)floor(cy + 0.5);
        pupil_psf(&m->pupil, z, cx - ix, cy - iy, m->buf);
        place_psf(m->buf, m->cgh.n, ix, iy, out, w, h);
        return;
    }
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    double t, p;
    psf_geometry(m, z, &t, &p);
    double dx = p * cos(t * PI / 180.0), dy = p * sin(t * PI / 180.0);
    add_gaussian(out, w, h, cx + dx, cy + dy, m->sigma, 0.5, gx, gy);
    add_gaussian(out, w, h, cx - dx, cy - dy, m->sigma, 0.5, gx, gy);
    free(gx);
    free(gy);
}

/* The all-in-focus reference: the same lens without the element, in focus
 * (optics: the clear pupil's diffraction-limited PSF at the wavelength;
 * two-lobe: one lobe at the centre). */
void psf_render_focus(psf_model *m, double cx, double cy, float *out, int w, int h)
{
    memset(out, 0, sizeof(float) * (size_t)w * (size_t)h);
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, m->lambda_nm);
        int ix = (int)floor(cx + 0.5), iy = (int)floor(cy + 0.5);
        pupil_psf(&m->clear, m->op.z0_mm, cx - ix, cy - iy, m->buf);
        place_psf(m->buf, m->cgh.n, ix, iy, out, w, h);
        return;
    }
    double *gx = xmalloc(sizeof(double) * (size_t)w);
    double *gy = xmalloc(sizeof(double) * (size_t)h);
    add_gaussian(out, w, h, cx, cy, m->sigma, 1.0, gx, gy);
    free(gx);
    free(gy);
}

static void describe_optics(FILE *f, const optics_params *op)
{
    fprintf(f, "lambda_design %.6g nm\nfnumber %.6g\nfocal %.6g mm\naperture %.6g mm\npixel %.6g um\n", op->lambda_nm,
            op->fnum, op->focal_mm, 2 * optics_aperture_mm(op), op->pixel_um);
    fprintf(f, "z_focus %.6g mm\ndesign_range %.6g .. %.6g mm\nnfft %d\n", op->z0_mm, op->znear_mm, op->zfar_mm,
            op->nfft);
}

void psf_describe(FILE *f, psf_model *m)
{
    if (m->kind == PSF_OPTICS) {
        fprintf(f, "psf_model optics (Fourier optics of a designed phase-only CGH)\n");
        fprintf(f, "cgh %s\n", m->cgh_path ? m->cgh_path : "(designed for this run)");
        describe_optics(f, &m->op);
        fprintf(f, "lg_waist %.6g pupil radii\n", m->cgh.waist);
        return;
    }
    fprintf(f, "psf_model two_lobe\n");
    fprintf(f, "psf_theta %.6g deg at %.6g mm, %.6g deg at %.6g mm (linear, wrapped to [0,180))\n", m->tha, m->za,
            m->thb, m->zb);
    fprintf(f, "psf_p %.6g px at %.6g mm, %.6g px/mm\n", m->p0, m->zref, m->dpdz);
    fprintf(f, "psf_sigma %.6g px\n", m->sigma);
}
