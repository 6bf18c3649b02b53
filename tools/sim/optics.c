/*
 * Fourier optics of the double-helix camera (docs/algorithm.md §1).
 *
 * Sampling: an nfft×nfft grid holds the pupil; its FFT is the field in the
 * image plane sampled at λ·F#·D/nfft per sample for a pupil D samples
 * across, so D = nfft·pixel/(λ·F#) makes one PSF sample one sensor pixel.
 * Arrays are row-major with the pupil (and every centred PSF) centred at
 * (n/2, n/2); x = column, y = row, θ from +x towards +y.
 *
 * Design: the equal-energy superposition of the Gauss-Laguerre modes
 * (p, l) = (0,2) (1,4) (2,6) (3,8) (4,10) in the pupil, cut by the aperture,
 * gives the target: its defocused PSFs rotate, since a mode's defocus
 * phase grows with its order 2p+l = 2l−2, i.e. in proportion to l, which is a
 * rotation. That field needs an amplitude mask; multi-plane Gerchberg-Saxton
 * turns it into a phase-only element: for each of P defocus planes,
 * pupil → PSF, the target amplitude imposed inside a window around the
 * lobes (outside left free), back to the pupil; the P pupils are averaged
 * and only the phase kept.
 */
#include "optics.h"

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "imgio.h"
#include "outfile.h"
#include "preview.h"
#include "toolutil.h"

#define PI 3.14159265358979323846
#define TWO_PI (2.0 * PI)

static const int lg_modes[5][2] = {{0, 2}, {1, 4}, {2, 6}, {3, 8}, {4, 10}}; /* (p_r, l) */

void optics_defaults(optics_params *op)
{
    op->lambda_nm = 550.0;
    op->fnum = 8.4;
    op->focal_mm = 83.0;
    op->pixel_um = 1.4;
    op->z0_mm = 1000.0;
    op->znear_mm = 920.0;
    op->zfar_mm = 1080.0;
    op->nfft = 256;
    op->planes = 9;
    op->iters = 40;
    op->waist = 0.0;
    op->rotation_deg = 170.0;
    op->theta_mid_deg = 90.0;
    op->window = 0.2;
    op->push = 1.0;
    op->oversize = 1.1;
}

double optics_aperture_mm(const optics_params *op)
{
    return op->focal_mm / (2.0 * op->fnum);
}

double optics_pupil_radius(const optics_params *op, int nfft, double lambda_nm)
{
    return 0.5 * nfft * op->pixel_um * 1e3 / (lambda_nm * op->fnum);
}

double optics_defocus_rad(const optics_params *op, double z_mm, double lambda_nm)
{
    double a = optics_aperture_mm(op);
    double w20 = 0.5 * a * a * (1.0 / op->z0_mm - 1.0 / z_mm); /* mm */
    return TWO_PI * w20 / (lambda_nm * 1e-6);
}

static int seterr(char *err, size_t errlen, const char *msg)
{
    snprintf(err, errlen, "%s", msg);
    return -1;
}

/* --------------------------------------------------------- PSF analysis */

void psf_lobes(const double *psf, int n, double rmax, double *theta_deg, double *p_px)
{
    int c = n / 2, bi = c, bj = c + 1, i, j;
    double best = -1.0, r2 = rmax * rmax;
    for (i = 1; i < n - 1; i++)
        for (j = 1; j < n - 1; j++) {
            double dy = i - c, dx = j - c, v = psf[(size_t)i * n + j];
            /* one half-plane: the pair is point-symmetric */
            if (dx * dx + dy * dy > r2 || dy < 0 || (dy == 0 && dx <= 0))
                continue;
            if (v > best) {
                best = v;
                bi = i;
                bj = j;
            }
        }
    /* Centroid of the lobe's upper half (intensity above half its peak)
     * within 3 px, the window re-centred on the centroid a few times: a
     * DH lobe is no Gaussian, and a 3×3 fit would lock to pixels. */
    double x = bj, y = bi, half = 0.5 * best;
    for (int it = 0; it < 5; it++) {
        double sw = 0, sx = 0, sy = 0;
        for (i = (int)floor(y - 3); i <= (int)ceil(y + 3); i++)
            for (j = (int)floor(x - 3); j <= (int)ceil(x + 3); j++) {
                if (i < 0 || j < 0 || i >= n || j >= n || (i - y) * (i - y) + (j - x) * (j - x) > 9.0)
                    continue;
                double v = psf[(size_t)i * n + j] - half;
                if (v > 0) {
                    sw += v;
                    sx += v * j;
                    sy += v * i;
                }
            }
        if (!(sw > 0))
            break;
        x = sx / sw;
        y = sy / sw;
    }
    double dx = x - c, dy = y - c, th = atan2(dy, dx) * 180.0 / PI;
    th = fmod(th + 360.0, 180.0);
    *theta_deg = th;
    *p_px = sqrt(dx * dx + dy * dy);
}

double psf_lobe_share(const double *psf, int n, double theta_deg, double p_px, double r)
{
    double c = n / 2, ox = p_px * cos(theta_deg * PI / 180.0), oy = p_px * sin(theta_deg * PI / 180.0);
    double s = 0.0, tot = 0.0, r2 = r * r;
    int i, j;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double v = psf[(size_t)i * n + j], ax = j - c - ox, ay = i - c - oy, bx = j - c + ox, by = i - c + oy;
            tot += v;
            if (ax * ax + ay * ay <= r2 || bx * bx + by * by <= r2)
                s += v;
        }
    return tot > 0 ? s / tot : 0.0;
}

/* |F|² of a wrapped-layout spectrum into a centred, normalised array. */
static void centred_intensity(const cpx *f, int n, double *out)
{
    double tot = 0.0;
    int i, j, h = n / 2;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            const cpx *z = f + (size_t)i * n + j;
            double v = z->re * z->re + z->im * z->im;
            out[(size_t)((i + h) % n) * n + (j + h) % n] = v;
            tot += v;
        }
    if (tot > 0)
        for (i = 0; i < n * n; i++)
            out[i] /= tot;
}

/* ----------------------------------------------------------- LG modes */

/* Generalised Laguerre L_p^α(x) by the three-term recurrence. */
static double laguerre(int p, double alpha, double x)
{
    double l0 = 1.0, l1 = 1.0 + alpha - x;
    int k;
    if (p == 0)
        return l0;
    for (k = 1; k < p; k++) {
        double l2 = ((2 * k + 1 + alpha - x) * l1 - (k + alpha) * l0) / (k + 1);
        l0 = l1;
        l1 = l2;
    }
    return l1;
}

/* Equal-energy LG superposition over the whole grid (u in pupil radii),
 * rotated by alpha (radians): mode l gets exp(−i·l·alpha). */
static void lg_field(cpx *u, int n, double radius, double w, double alpha)
{
    size_t nn = (size_t)n * n;
    int m, i, j;
    memset(u, 0, sizeof(cpx) * nn);
    for (m = 0; m < 5; m++) {
        int p = lg_modes[m][0], l = lg_modes[m][1];
        double e = 0.0, s;
        /* energy of the mode on the grid, for the equal-energy weights */
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) {
                double x = (j - n / 2) / radius, y = (i - n / 2) / radius, r2 = x * x + y * y;
                double t = 2.0 * r2 / (w * w);
                double a = pow(sqrt(t), l) * laguerre(p, l, t) * exp(-r2 / (w * w));
                e += a * a;
            }
        s = e > 0 ? 1.0 / sqrt(e) : 0.0;
        for (i = 0; i < n; i++)
            for (j = 0; j < n; j++) {
                double x = (j - n / 2) / radius, y = (i - n / 2) / radius, r2 = x * x + y * y;
                double t = 2.0 * r2 / (w * w);
                double a = s * pow(sqrt(t), l) * laguerre(p, l, t) * exp(-r2 / (w * w));
                double ph = l * (atan2(y, x) - alpha);
                u[(size_t)i * n + j].re += a * cos(ph);
                u[(size_t)i * n + j].im += a * sin(ph);
            }
    }
}

/*
 * Waist w (pupil radii) for a wanted rotation. A Gaussian pupil field
 * exp(−ρ²/w²) with the defocus exp(iψρ²) is a beam ψ·w² Rayleigh ranges
 * from its waist; mode (p, l) then gains the Gouy phase (2p+l+1)·atan(ψw²)
 * and with 2p+l = 2l−2 the pattern turns by 2·atan(ψw²). The aperture and the
 * phase-only step bend this a little; the design report gives the truth.
 */
static double waist_for_rotation(double psi_lo, double psi_hi, double rot_rad)
{
    double lo = 0.02, hi = 2.0;
    int it;
    for (it = 0; it < 100; it++) {
        double w = 0.5 * (lo + hi), w2 = w * w;
        double r = 2.0 * (atan(psi_hi * w2) - atan(psi_lo * w2));
        if (fabs(r) < rot_rad)
            lo = w;
        else
            hi = w;
    }
    return 0.5 * (lo + hi);
}

/* ------------------------------------------------------------- design */

typedef struct {
    int n, row_lo, row_hi;
    double radius, oversize;
    double *rho2;
    unsigned char *inside; /* 1 in the pupil, 2 in the oversize ring */
} grid_t;

static int grid_init(grid_t *g, int n, double radius, double oversize)
{
    int i, j;
    g->n = n;
    g->radius = radius;
    g->oversize = oversize;
    g->rho2 = malloc(sizeof(double) * (size_t)n * n);
    g->inside = malloc((size_t)n * n);
    if (!g->rho2 || !g->inside)
        return -1;
    g->row_lo = n;
    g->row_hi = 0;
    for (i = 0; i < n; i++)
        for (j = 0; j < n; j++) {
            double x = (j - n / 2) / radius, y = (i - n / 2) / radius, r2 = x * x + y * y;
            size_t k = (size_t)i * n + j;
            g->rho2[k] = r2;
            g->inside[k] = r2 <= 1.0 ? 1 : r2 <= oversize * oversize ? 2 : 0;
            if (g->inside[k]) {
                g->row_lo = i < g->row_lo ? i : g->row_lo;
                g->row_hi = i + 1 > g->row_hi ? i + 1 : g->row_hi;
            }
        }
    return 0;
}

static void grid_free(grid_t *g)
{
    free(g->rho2);
    free(g->inside);
}

/* Phase-only pupil with defocus psi into work, then to the PSF plane. */
static void propagate(const cfft_plan *pl, const grid_t *g, const double *phi, double psi, cpx *work)
{
    size_t nn = (size_t)g->n * g->n, k;
    for (k = 0; k < nn; k++) {
        if (g->inside[k] == 1) {
            double a = phi[k] + psi * g->rho2[k];
            work[k].re = cos(a);
            work[k].im = sin(a);
        } else {
            work[k].re = work[k].im = 0.0;
        }
    }
    cfft_2d(pl, pl, work, 0, g->row_lo, g->row_hi, 0);
}

int cgh_design(cgh_t *c, const optics_params *op, void (*progress)(long, long), cgh_report *rep, char *err,
               size_t errlen)
{
    const int n = op->nfft, P = op->planes;
    const double radius = optics_pupil_radius(op, n, op->lambda_nm);
    const size_t nn = (size_t)n * n;
    double t0 = tool_now();
    cfft_plan pl;
    grid_t g;
    cpx *u = NULL, *work = NULL, *acc = NULL;
    float *target = NULL;
    unsigned char *win = NULL;
    double *phi = NULL, *psf = NULL, *psi = NULL;
    int rc = -1, it, j;
    size_t k;

    memset(c, 0, sizeof *c);
    memset(rep, 0, sizeof *rep);
    memset(&g, 0, sizeof g);
    memset(&pl, 0, sizeof pl);
    if (radius * op->oversize > 0.5 * n - 2.0) {
        snprintf(err, errlen,
                 "design: the pupil (%.1f samples across) does not fit a %d grid: pixel %.3g um is too large "
                 "for lambda %.0f nm at F/%.3g (the PSF would be undersampled)",
                 2 * radius, n, op->pixel_um, op->lambda_nm, op->fnum);
        return -1;
    }
    if (radius < 12.0) {
        snprintf(err, errlen, "design: the pupil is only %.1f samples across; use a larger --nfft", 2 * radius);
        return -1;
    }
    if (!(op->znear_mm < op->zfar_mm) || P < 1) {
        snprintf(err, errlen, "design: need znear < zfar and at least one plane");
        return -1;
    }
    if (cfft_init(&pl, n) != 0 || grid_init(&g, n, radius, op->oversize) != 0)
        goto oom;
    u = malloc(sizeof(cpx) * nn);
    work = malloc(sizeof(cpx) * nn);
    acc = malloc(sizeof(cpx) * nn);
    phi = malloc(sizeof(double) * nn);
    psf = malloc(sizeof(double) * nn);
    psi = malloc(sizeof(double) * (size_t)P);
    target = malloc(sizeof(float) * nn * (size_t)P);
    win = malloc(nn * (size_t)P);
    c->phase = calloc(nn, sizeof(float));
    if (!u || !work || !acc || !phi || !psf || !psi || !target || !win || !c->phase)
        goto oom;

    double psi_lo = optics_defocus_rad(op, op->znear_mm, op->lambda_nm);
    double psi_hi = optics_defocus_rad(op, op->zfar_mm, op->lambda_nm);
    double w = op->waist > 0 ? op->waist : waist_for_rotation(psi_lo, psi_hi, op->rotation_deg * PI / 180.0);
    double zmid = 0.5 * (op->znear_mm + op->zfar_mm), psi_mid = optics_defocus_rad(op, zmid, op->lambda_nm);
    for (j = 0; j < P; j++) {
        double z = P == 1 ? zmid : op->znear_mm + (op->zfar_mm - op->znear_mm) * j / (P - 1);
        psi[j] = optics_defocus_rad(op, z, op->lambda_nm);
    }

    /* Orientation: measure the unrotated target's θ at mid-range, then turn
     * the modes so that the middle of the range has theta_mid. */
    double alpha = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        double th, p;
        lg_field(u, n, radius, w, alpha);
        for (k = 0; k < nn; k++) {
            if (g.inside[k] == 1) {
                double a = psi_mid * g.rho2[k], cr = cos(a), ci = sin(a);
                work[k].re = u[k].re * cr - u[k].im * ci;
                work[k].im = u[k].re * ci + u[k].im * cr;
            } else {
                work[k].re = work[k].im = 0.0;
            }
        }
        cfft_2d(&pl, &pl, work, 0, g.row_lo, g.row_hi, 0);
        centred_intensity(work, n, psf);
        psf_lobes(psf, n, 0.25 * n, &th, &p);
        if (pass == 0)
            alpha = (op->theta_mid_deg - th) * PI / 180.0;
    }

    /* Targets: |PSF| of the aperture-cut LG field in each plane, scaled to
     * unit energy inside its window. */
    for (j = 0; j < P; j++) {
        float *tj = target + nn * (size_t)j;
        unsigned char *wj = win + nn * (size_t)j;
        double mx = 0.0, e = 0.0;
        for (k = 0; k < nn; k++) {
            if (g.inside[k] == 1) {
                double a = psi[j] * g.rho2[k], cr = cos(a), ci = sin(a);
                work[k].re = u[k].re * cr - u[k].im * ci;
                work[k].im = u[k].re * ci + u[k].im * cr;
            } else {
                work[k].re = work[k].im = 0.0;
            }
        }
        cfft_2d(&pl, &pl, work, 0, g.row_lo, g.row_hi, 0);
        for (k = 0; k < nn; k++) {
            double v = work[k].re * work[k].re + work[k].im * work[k].im;
            tj[k] = (float)v;
            mx = v > mx ? v : mx;
        }
        memset(wj, 0, nn);
        for (int i = 0; i < n; i++)
            for (int jj = 0; jj < n; jj++) {
                /* threshold, dilated by one sample (wrapped layout) */
                int hit = 0;
                for (int di = -1; di <= 1 && !hit; di++)
                    for (int dj = -1; dj <= 1 && !hit; dj++)
                        hit = tj[(size_t)((i + di + n) % n) * n + (jj + dj + n) % n] >= op->window * mx;
                wj[(size_t)i * n + jj] = (unsigned char)hit;
            }
        for (k = 0; k < nn; k++)
            if (wj[k])
                e += tj[k];
        for (k = 0; k < nn; k++)
            tj[k] = wj[k] ? (float)sqrt(tj[k] / e) : 0.0f;
    }

    /* Start from the target field's phase. */
    for (k = 0; k < nn; k++)
        phi[k] = atan2(u[k].im, u[k].re);

    for (it = 0; it < op->iters; it++) {
        double share = 0.0;
        memset(acc, 0, sizeof(cpx) * nn);
        for (j = 0; j < P; j++) {
            const float *tj = target + nn * (size_t)j;
            const unsigned char *wj = win + nn * (size_t)j;
            double ew = 0.0, et = 0.0, s;
            propagate(&pl, &g, phi, psi[j], work);
            for (k = 0; k < nn; k++) {
                double v = work[k].re * work[k].re + work[k].im * work[k].im;
                et += v;
                if (wj[k])
                    ew += v;
            }
            share += ew / et;
            /* Inside the window the target's shape, carrying the energy the
             * window has plus `push` of what lies outside (push 1: all of
             * it); outside, the field is left as it is. Asking for more than
             * the window holds is what moves light into the lobes: with
             * push 0 the iteration only reshapes it. */
            s = sqrt(ew + op->push * (et - ew));
            for (k = 0; k < nn; k++) {
                if (!wj[k])
                    continue;
                double a = sqrt(work[k].re * work[k].re + work[k].im * work[k].im);
                if (a > 0) {
                    work[k].re *= s * tj[k] / a;
                    work[k].im *= s * tj[k] / a;
                } else {
                    work[k].re = s * tj[k];
                    work[k].im = 0.0;
                }
            }
            cfft_2d(&pl, &pl, work, 1, g.row_lo, g.row_hi, 1);
            for (k = 0; k < nn; k++) {
                if (!g.inside[k])
                    continue;
                double a = -psi[j] * g.rho2[k], cr = cos(a), ci = sin(a);
                acc[k].re += work[k].re * cr - work[k].im * ci;
                acc[k].im += work[k].re * ci + work[k].im * cr;
            }
        }
        share /= P;
        if (it == 0)
            rep->gs_start = share;
        rep->gs_end = share;
        for (k = 0; k < nn; k++)
            if (g.inside[k])
                phi[k] = atan2(acc[k].im, acc[k].re);
        if (progress)
            progress(it + 1, op->iters);
    }

    c->op = *op;
    c->op.waist = w;
    c->n = n;
    c->radius = radius;
    c->waist = w;
    for (k = 0; k < nn; k++) {
        if (!g.inside[k])
            continue;
        double a = fmod(phi[k], TWO_PI);
        if (a < 0)
            a += TWO_PI;
        if (a >= TWO_PI)
            a = 0.0;
        c->phase[k] = (float)a;
    }
    rc = 0;
    goto done;
oom:
    seterr(err, errlen, "design: out of memory");
    free(c->phase);
    c->phase = NULL;
done:
    rep->seconds = tool_now() - t0;
    cfft_free(&pl);
    grid_free(&g);
    free(u);
    free(work);
    free(acc);
    free(phi);
    free(psf);
    free(psi);
    free(target);
    free(win);
    return rc;
}

void cgh_free(cgh_t *c)
{
    free(c->phase);
    memset(c, 0, sizeof *c);
}

/* ---------------------------------------------------------------- files */

static void stem_path(char *out, size_t cap, const char *pfm, const char *ext)
{
    size_t n = strlen(pfm);
    if (n >= 4 && strcmp(pfm + n - 4, ".pfm") == 0)
        n -= 4;
    snprintf(out, cap, "%.*s%s", (int)n, pfm, ext);
}

int cgh_save(const cgh_t *c, const char *pfm_path, const cgh_report *rep, char *err, size_t errlen)
{
    char path[4096];
    const optics_params *op = &c->op;
    int n = c->n;
    if (pfm_write(pfm_path, c->phase, n, n, 1, err, errlen) != 0)
        return -1;

    /* The element's square at native resolution, phase 0..2π → 0..255. */
    int half = (int)ceil(c->radius * op->oversize) + 1, side = 2 * half + 1;
    float *v = malloc(sizeof(float) * (size_t)side * side);
    if (!v)
        return seterr(err, errlen, "out of memory");
    for (int i = 0; i < side; i++)
        for (int j = 0; j < side; j++) {
            int y = n / 2 - half + i, x = n / 2 - half + j;
            v[(size_t)i * side + j] = (y >= 0 && y < n && x >= 0 && x < n) ? c->phase[(size_t)y * n + x] : 0.0f;
        }
    stem_path(path, sizeof path, pfm_path, ".pgm");
    int rcw = img_write_pnm_float(path, v, side, side, 1, 0.0f, (float)TWO_PI, 255, err, errlen);
    if (rcw == 0) {
        /* A 4× preview, the aperture stop marked by a thin ring. */
        int s4 = 4 * side;
        float *big = malloc(sizeof(float) * (size_t)s4 * s4);
        if (!big) {
            free(v);
            return seterr(err, errlen, "out of memory");
        }
        for (int i = 0; i < s4; i++)
            for (int j = 0; j < s4; j++) {
                double y = (i + 0.5) / 4.0 - 0.5 - half, x = (j + 0.5) / 4.0 - 0.5 - half;
                double r = sqrt(x * x + y * y) / c->radius;
                float val = v[(size_t)(i / 4) * side + j / 4];
                if (fabs(r - 1.0) * c->radius < 0.15)
                    val = (float)PI;
                big[(size_t)i * s4 + j] = val;
            }
        stem_path(path, sizeof path, pfm_path, ".png");
        rcw = preview_image_png(path, big, s4, s4, 1, 0.0f, (float)TWO_PI, err, errlen);
        free(big);
    }
    free(v);
    if (rcw != 0)
        return -1;

    stem_path(path, sizeof path, pfm_path, ".txt");
    outfile out;
    if (outfile_open(&out, path, 0, err, errlen) != 0)
        return -1;
    FILE *f = out.f;
    fprintf(f, "dhpsf-cgh 1\n");
    fprintf(f, "# phase-only double-helix element; phase in the .pfm, radians at lambda_nm\n");
    fprintf(f, "lambda_nm %.17g\nfnum %.17g\nfocal_mm %.17g\npixel_um %.17g\nz0_mm %.17g\n", op->lambda_nm, op->fnum,
            op->focal_mm, op->pixel_um, op->z0_mm);
    fprintf(f, "znear_mm %.17g\nzfar_mm %.17g\nnfft %d\nplanes %d\niters %d\n", op->znear_mm, op->zfar_mm, op->nfft,
            op->planes, op->iters);
    fprintf(f, "waist %.17g\nrotation_deg %.17g\ntheta_mid_deg %.17g\nwindow %.17g\noversize %.17g\n", c->waist,
            op->rotation_deg, op->theta_mid_deg, op->window, op->oversize);
    fprintf(f, "push %.17g\nradius_px %.17g\n", op->push, c->radius);
    if (rep) {
        fprintf(f, "# report (design wavelength, %.0f..%.0f mm)\n", op->znear_mm, op->zfar_mm);
        fprintf(f, "# rotation %.1f deg, %.3f deg/mm at z0, straight-line RMS %.2f deg\n", rep->rotation_deg,
                rep->rate_deg_mm, rep->lin_rms_deg);
        fprintf(f, "# lobe separation %.2f px at z0 (%.2f .. %.2f px over the range)\n", rep->sep_focus_px,
                rep->sep_min_px, rep->sep_max_px);
        fprintf(f, "# two main lobes hold %.1f%% of the energy at z0 (min %.1f%%, mean %.1f%%); clear pupil %.1f%%\n",
                100 * rep->share_focus, 100 * rep->share_min, 100 * rep->share_mean, 100 * rep->clear_share);
        fprintf(f, "# GS window share %.1f%% -> %.1f%%, %.2f s\n", 100 * rep->gs_start, 100 * rep->gs_end,
                rep->seconds);
    }
    return outfile_commit(&out, err, errlen);
}

int cgh_load(cgh_t *c, const char *pfm_path, char *err, size_t errlen)
{
    char path[4096], e2[512], *text = NULL, *line, *next;
    size_t len;
    int w, h, ch, got = 0;
    memset(c, 0, sizeof *c);
    optics_defaults(&c->op);
    stem_path(path, sizeof path, pfm_path, ".txt");
    if (tool_read_file(path, 1u << 20, &text, &len, e2, sizeof e2) != 0) {
        snprintf(err, errlen, "%s (the element's parameters, written by 'dhpsf-sim design')", e2);
        return -1;
    }
    if (strncmp(text, "dhpsf-cgh 1\n", 12) != 0) {
        snprintf(err, errlen, "%s: not a 'dhpsf-cgh 1' file", path);
        free(text);
        return -1;
    }
    for (line = text; line; line = next) {
        char key[64];
        double v;
        next = strchr(line, '\n');
        if (next)
            *next++ = 0;
        if (*line == '#' || *line == 0 || strncmp(line, "dhpsf-cgh", 9) == 0)
            continue;
        if (sscanf(line, "%63s %lf", key, &v) != 2 || !isfinite(v)) {
            snprintf(err, errlen, "%s: bad line '%s'", path, line);
            free(text);
            return -1;
        }
        got++;
        if (!strcmp(key, "lambda_nm"))
            c->op.lambda_nm = v;
        else if (!strcmp(key, "fnum"))
            c->op.fnum = v;
        else if (!strcmp(key, "focal_mm"))
            c->op.focal_mm = v;
        else if (!strcmp(key, "pixel_um"))
            c->op.pixel_um = v;
        else if (!strcmp(key, "z0_mm"))
            c->op.z0_mm = v;
        else if (!strcmp(key, "znear_mm"))
            c->op.znear_mm = v;
        else if (!strcmp(key, "zfar_mm"))
            c->op.zfar_mm = v;
        else if (!strcmp(key, "nfft"))
            c->op.nfft = (int)v;
        else if (!strcmp(key, "planes"))
            c->op.planes = (int)v;
        else if (!strcmp(key, "iters"))
            c->op.iters = (int)v;
        else if (!strcmp(key, "waist"))
            c->op.waist = c->waist = v;
        else if (!strcmp(key, "rotation_deg"))
            c->op.rotation_deg = v;
        else if (!strcmp(key, "theta_mid_deg"))
            c->op.theta_mid_deg = v;
        else if (!strcmp(key, "window"))
            c->op.window = v;
        else if (!strcmp(key, "oversize"))
            c->op.oversize = v;
        else if (!strcmp(key, "push"))
            c->op.push = v;
        else if (!strcmp(key, "radius_px"))
            c->radius = v;
        else
            got--;
    }
    free(text);
    if (got < 17 || !(c->op.lambda_nm > 0) || !(c->op.fnum > 0) || !(c->op.pixel_um > 0) || !(c->op.focal_mm > 0) ||
        !(c->op.z0_mm > 0) || !(c->radius > 0)) {
        snprintf(err, errlen, "%s: incomplete or invalid element parameters", path);
        return -1;
    }
    if (pfm_read(pfm_path, &c->phase, &w, &h, &ch, err, errlen) != 0)
        return -1;
    if (w != h || ch != 1 || w != c->op.nfft) {
        snprintf(err, errlen, "%s: expected a 1-channel %dx%d phase map, got %dx%d x%d", pfm_path, c->op.nfft,
                 c->op.nfft, w, h, ch);
        free(c->phase);
        c->phase = NULL;
        return -1;
    }
    c->n = w;
    return 0;
}

/* --------------------------------------------------------------- pupils */

int pupil_init(pupil_t *p, const optics_params *op, const cgh_t *cgh, int nfft, double lambda_nm, char *err,
               size_t errlen)
{
    const size_t nn = (size_t)nfft * nfft;
    int i, j;
    memset(p, 0, sizeof *p);
    p->n = nfft;
    p->op = op;
    p->lambda_nm = lambda_nm;
    p->radius = optics_pupil_radius(op, nfft, lambda_nm);
    if (p->radius > 0.5 * nfft - 2.0) {
        snprintf(err, errlen,
                 "the pupil at %.0f nm is %.1f samples across, more than a %d grid holds: the %.3g um pixels "
                 "undersample the PSF",
                 lambda_nm, 2 * p->radius, nfft, op->pixel_um);
        return -1;
    }
    if (p->radius < 4.0) {
        snprintf(err, errlen, "the pupil at %.0f nm is only %.1f samples across (use a larger nfft)", lambda_nm,
                 2 * p->radius);
        return -1;
    }
    if (cfft_init(&p->plan, nfft) != 0)
        goto oom;
    p->field = calloc(nn, sizeof(cpx));
    p->rho2 = malloc(sizeof(double) * nn);
    p->work = malloc(sizeof(cpx) * nn);
    if (!p->field || !p->rho2 || !p->work)
        goto oom;
    p->row_lo = nfft;
    p->row_hi = 0;
    const int exact = cgh && cgh->n == nfft && fabs(cgh->radius - p->radius) < 1e-9;
    const double scale = cgh ? cgh->op.lambda_nm / lambda_nm : 1.0;
    for (i = 0; i < nfft; i++)
        for (j = 0; j < nfft; j++) {
            double x = (j - nfft / 2) / p->radius, y = (i - nfft / 2) / p->radius, r2 = x * x + y * y;
            size_t k = (size_t)i * nfft + j;
            p->rho2[k] = r2;
            if (r2 > 1.0)
                continue;
            p->row_lo = i < p->row_lo ? i : p->row_lo;
            p->row_hi = i + 1 > p->row_hi ? i + 1 : p->row_hi;
            double ph = 0.0;
            if (cgh && exact) {
                ph = cgh->phase[k];
            } else if (cgh) {
                /* Bilinear in exp(iφ): across a 2π wrap the phase itself
                 * would interpolate to nonsense, the phasor does not. */
                const int nd = cgh->n;
                double xd = x * cgh->radius + nd / 2, yd = y * cgh->radius + nd / 2;
                int x0 = (int)floor(xd), y0 = (int)floor(yd);
                double fx = xd - x0, fy = yd - y0, re = 0.0, im = 0.0;
                for (int a = 0; a < 2; a++)
                    for (int b = 0; b < 2; b++) {
                        int yy = y0 + a, xx = x0 + b;
                        double wgt = (a ? fy : 1 - fy) * (b ? fx : 1 - fx);
                        if (yy < 0 || yy >= nd || xx < 0 || xx >= nd)
                            continue;
                        double q = cgh->phase[(size_t)yy * nd + xx];
                        re += wgt * cos(q);
                        im += wgt * sin(q);
                    }
                ph = atan2(im, re);
                if (ph < 0)
                    ph += TWO_PI;
            }
            /* A thin element of fixed height: phase ∝ 1/λ. */
            ph *= scale;
            p->field[k].re = cos(ph);
            p->field[k].im = sin(ph);
        }
    return 0;
oom:
    pupil_free(p);
    return seterr(err, errlen, "out of memory (pupil)");
}

void pupil_free(pupil_t *p)
{
    cfft_free(&p->plan);
    free(p->field);
    free(p->rho2);
    free(p->work);
    memset(p, 0, sizeof *p);
}

void pupil_psf(pupil_t *p, double z_mm, double dx, double dy, double *out)
{
    const int n = p->n;
    const double psi = optics_defocus_rad(p->op, z_mm, p->lambda_nm);
    int i, j;
    for (i = 0; i < n; i++) {
        cpx *w = p->work + (size_t)i * n;
        const cpx *f = p->field + (size_t)i * n;
        const double *r2 = p->rho2 + (size_t)i * n;
        if (i < p->row_lo || i >= p->row_hi)
            continue; /* cfft_2d zeroes rows outside the range */
        for (j = 0; j < n; j++) {
            if (r2[j] > 1.0) {
                w[j].re = w[j].im = 0.0;
                continue;
            }
            /* defocus, and a shift of (dx, dy) px by the shift theorem */
            double a = psi * r2[j] + TWO_PI * ((j - n / 2) * dx + (i - n / 2) * dy) / n;
            double cr = cos(a), ci = sin(a);
            w[j].re = f[j].re * cr - f[j].im * ci;
            w[j].im = f[j].re * ci + f[j].im * cr;
        }
    }
    cfft_2d(&p->plan, &p->plan, p->work, 0, p->row_lo, p->row_hi, 0);
    centred_intensity(p->work, n, out);
}

/* ------------------------------------------------------------- report */

int cgh_evaluate(const cgh_t *c, double lambda_nm, int nz, cgh_report *rep, FILE *csv, char *err, size_t errlen)
{
    const optics_params *op = &c->op;
    const int n = c->n;
    pupil_t dh, clear;
    double *psf = malloc(sizeof(double) * (size_t)n * n);
    double *th = malloc(sizeof(double) * (size_t)nz), *zz = malloc(sizeof(double) * (size_t)nz);
    double r_lobe = 1.22 * lambda_nm * 1e-3 * op->fnum / op->pixel_um, clear_peak = 0.0;
    int i, rc = -1;
    if (!psf || !th || !zz || nz < 3) {
        seterr(err, errlen, "out of memory");
        goto out0;
    }
    if (pupil_init(&clear, op, NULL, n, lambda_nm, err, errlen) != 0)
        goto out0;
    if (pupil_init(&dh, op, c, n, lambda_nm, err, errlen) != 0) {
        pupil_free(&clear);
        goto out0;
    }
    pupil_psf(&clear, op->z0_mm, 0, 0, psf);
    for (i = 0; i < n * n; i++)
        clear_peak = psf[i] > clear_peak ? psf[i] : clear_peak;
    rep->clear_share = psf_lobe_share(psf, n, 0.0, 0.0, r_lobe);
    rep->share_min = 1.0;
    rep->share_mean = 0.0;
    rep->sep_min_px = 1e30;
    rep->sep_max_px = 0.0;
    rep->peak_ratio_min = 1e30;
    if (csv)
        fprintf(csv, "z_mm,lambda_nm,theta_deg,p_px,separation_um,lobe_share,peak_ratio\n");
    for (i = 0; i < nz; i++) {
        double z = op->znear_mm + (op->zfar_mm - op->znear_mm) * i / (nz - 1), t, p, s, mx = 0.0;
        pupil_psf(&dh, z, 0, 0, psf);
        psf_lobes(psf, n, 0.25 * n, &t, &p);
        s = psf_lobe_share(psf, n, t, p, r_lobe);
        for (int k = 0; k < n * n; k++)
            mx = psf[k] > mx ? psf[k] : mx;
        if (i > 0) { /* unwrap: the short way round */
            double d = t - fmod(th[i - 1], 180.0);
            d -= 180.0 * floor(d / 180.0 + 0.5);
            t = th[i - 1] + d;
        }
        th[i] = t;
        zz[i] = z;
        rep->share_min = s < rep->share_min ? s : rep->share_min;
        rep->share_mean += s / nz;
        rep->sep_min_px = 2 * p < rep->sep_min_px ? 2 * p : rep->sep_min_px;
        rep->sep_max_px = 2 * p > rep->sep_max_px ? 2 * p : rep->sep_max_px;
        rep->peak_ratio_min = mx / clear_peak < rep->peak_ratio_min ? mx / clear_peak : rep->peak_ratio_min;
        if (csv)
            fprintf(csv, "%.3f,%.1f,%.3f,%.4f,%.3f,%.4f,%.4f\n", z, lambda_nm, fmod(fmod(t, 180.0) + 180.0, 180.0), p,
                    2 * p * op->pixel_um, s, mx / clear_peak);
    }
    rep->rotation_deg = th[nz - 1] - th[0];
    {
        double mz = 0, mt = 0, szz = 0, szt = 0, ss = 0, b;
        for (i = 0; i < nz; i++) {
            mz += zz[i] / nz;
            mt += th[i] / nz;
        }
        for (i = 0; i < nz; i++) {
            szz += (zz[i] - mz) * (zz[i] - mz);
            szt += (zz[i] - mz) * (th[i] - mt);
        }
        b = szt / szz;
        for (i = 0; i < nz; i++) {
            double r = th[i] - (mt + b * (zz[i] - mz));
            ss += r * r;
        }
        rep->lin_rms_deg = sqrt(ss / nz);
    }
    {
        /* rate at z0 over ±5 mm: a single-pixel peak jitter would swamp a
         * shorter baseline */
        double t1, t2, p1, p2, h = 5.0;
        pupil_psf(&dh, op->z0_mm - h, 0, 0, psf);
        psf_lobes(psf, n, 0.25 * n, &t1, &p1);
        pupil_psf(&dh, op->z0_mm + h, 0, 0, psf);
        psf_lobes(psf, n, 0.25 * n, &t2, &p2);
        double d = t2 - t1;
        d -= 180.0 * floor(d / 180.0 + 0.5);
        rep->rate_deg_mm = d / (2 * h);
        pupil_psf(&dh, op->z0_mm, 0, 0, psf);
        psf_lobes(psf, n, 0.25 * n, &t1, &p1);
        rep->sep_focus_px = 2 * p1;
        rep->share_focus = psf_lobe_share(psf, n, t1, p1, r_lobe);
    }
    rc = 0;
    pupil_free(&dh);
    pupil_free(&clear);
out0:
    free(psf);
    free(th);
    free(zz);
    return rc;
}
