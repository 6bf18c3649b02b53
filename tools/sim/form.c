/* Image formation: the object through the PSF (per-depth kernels near, the optics' fields far). */
#include "sim.h"

/*
 * out = Σ_s o(s) · k_{idx(s)}(x − s) over sources s in the image extended by
 * the kernel radius R with the mirrored texture (and depth), so every image
 * pixel receives light from all sides. Kernels are (2R+1)² and centred;
 * kidx == NULL uses kernels[0] everywhere. A scatter: each source adds its
 * whole kernel, which keeps the loop a contiguous multiply-add per row.
 */
void form_image(const float *o, const int32_t *kidx, int w, int h, float *const *kernels, int R, float *out,
                       const char *what)
{
    int K = 2 * R + 1, pw = w + 2 * R, ph = h + 2 * R, aw = w + 4 * R, ah = h + 4 * R;
    float *acc = xcalloc((size_t)aw * (size_t)ah, sizeof(float));
    for (int sy = 0; sy < ph; sy++) {
        int yy = mirror(sy - R, h);
        for (int sx = 0; sx < pw; sx++) {
            size_t si = (size_t)yy * w + mirror(sx - R, w);
            float v = o[si];
            if (v == 0.0f)
                continue;
            const float *k = kernels[kidx ? kidx[si] : 0];
            float *a = acc + (size_t)sy * aw + sx;
            for (int ky = 0; ky < K; ky++) {
                float *ar = a + (size_t)ky * aw;
                const float *kr = k + (size_t)ky * K;
                for (int kx = 0; kx < K; kx++)
                    ar[kx] += v * kr[kx];
            }
        }
        if ((sy & 31) == 31 || sy == ph - 1)
            progress(what, sy + 1, ph);
    }
    for (int y = 0; y < h; y++)
        memcpy(out + (size_t)y * w, acc + (size_t)(y + 2 * R) * aw + 2 * R, sizeof(float) * (size_t)w);
    free(acc);
}

/* ----------------------------------------------------------------- scene */

/* Kernels for every 0.5 mm depth quantum in the map at the model's current
 * wavelength (two-lobe model), each normalised to sum 1. */
float **render_kernels(psf_model *m, long qlo, long nk, const int32_t *used, int R)
{
    int K = 2 * R + 1;
    float **kern = xcalloc((size_t)nk, sizeof(float *));
    for (long q = 0; q < nk; q++) {
        if (!used[q])
            continue; /* unused entries stay NULL and are never indexed */
        kern[q] = xmalloc(sizeof(float) * (size_t)K * K);
        psf_render(m, (q + qlo) / 2.0, R, R, kern[q], K, K);
        double s = 0.0;
        for (int i = 0; i < K * K; i++)
            s += kern[q][i];
        for (int i = 0; i < K * K; i++)
            kern[q][i] = (float)(kern[q][i] / s);
    }
    return kern;
}

static int pow2_at_least(int v)
{
    int p = 1;
    while (p < v)
        p <<= 1;
    return p;
}

/* The whole nfft² PSF field (centred) at depth quantum q, or the clear lens
 * in focus for q < 0. */
const double *psf_field(psf_model *m, long q)
{
    if (q < 0)
        pupil_psf(&m->clear, m->op.z0_mm, 0.0, 0.0, m->buf);
    else
        pupil_psf(&m->pupil, q / 2.0, 0.0, 0.0, m->buf);
    return m->buf;
}

/*
 * Layered image formation with the Fourier-optics PSF, Σ_k (mask_k·o) ∗ h(z_k)
 * with h over its whole nfft² field (side lobes and diffraction tails), in
 * two parts:
 *  - near: |dx|, |dy| ≤ R1 (lobes and first rings), exact for every 0.5 mm
 *    depth quantum, by direct summation (form_image);
 *  - far: the rest of the field, by FFT convolution per depth node. With at
 *    most 24 distinct depths the nodes are those depths (exact); otherwise
 *    nodes every `far_step` quanta with hat weights, i.e. the far field is
 *    interpolated linearly in z between nodes.
 * kidx == NULL: one kernel (the clear lens in focus, q_clear < 0) everywhere.
 * Sources beyond the border are the mirrored texture and depth.
 */
void form_optics(psf_model *m, const float *o, const int32_t *kidx, long qlo, long nk, const int32_t *used,
                        int w, int h, int R1, long far_step, float *out, const char *what)
{
    const int n = m->cgh.n, Rf = n / 2, K1 = 2 * R1 + 1;
    const int ew = w + 2 * Rf, eh = h + 2 * Rf, nx = pow2_at_least(ew), ny = pow2_at_least(eh);
    const long nq = kidx ? nk : 1;
    char label[96];

    /* near kernels */
    float **near = xcalloc((size_t)nq, sizeof(float *));
    for (long q = 0; q < nq; q++) {
        if (kidx && !used[q])
            continue;
        const double *f = psf_field(m, kidx ? q + qlo : -1);
        near[q] = xmalloc(sizeof(float) * (size_t)K1 * K1);
        for (int i = 0; i < K1; i++)
            for (int j = 0; j < K1; j++)
                near[q][(size_t)i * K1 + j] = (float)f[(size_t)(n / 2 - R1 + i) * n + n / 2 - R1 + j];
        snprintf(label, sizeof label, "%s: PSFs", what);
        progress(label, q + 1, nq);
    }
    form_image(o, kidx, w, h, near, R1, out, what);
    for (long q = 0; q < nq; q++)
        free(near[q]);
    free(near);

    /* far-field nodes (in quanta, relative to qlo) */
    long *node = xmalloc(sizeof(long) * (size_t)(nq + 2)), nn = 0, distinct = 0;
    for (long q = 0; q < nq; q++)
        distinct += !kidx || used[q];
    int exact = distinct <= 24;
    if (exact) {
        for (long q = 0; q < nq; q++)
            if (!kidx || used[q])
                node[nn++] = q;
    } else {
        long qa = 0, qb = nq - 1;
        while (!used[qa])
            qa++;
        while (!used[qb])
            qb--;
        for (long q = qa; q < qb; q += far_step)
            node[nn++] = q;
        node[nn++] = qb;
    }

    cfft_plan px, py;
    if (cfft_init(&px, nx) != 0 || cfft_init(&py, ny) != 0)
        die("out of memory (FFT %dx%d)", nx, ny);
    size_t nxy = (size_t)nx * ny;
    cpx *acc = xcalloc(nxy, sizeof(cpx)), *tw = xmalloc(sizeof(cpx) * nxy), *kw = xmalloc(sizeof(cpx) * nxy);
    snprintf(label, sizeof label, "%s: far field", what);
    for (long g = 0; g < nn; g++) {
        /* the PSF outside the near square, centred at (Rf, Rf) of kw: the
         * result comes out shifted by (Rf, Rf), which the crop undoes */
        const double *f = psf_field(m, kidx ? node[g] + qlo : -1);
        memset(kw, 0, sizeof(cpx) * nxy);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                if (abs(i - n / 2) <= R1 && abs(j - n / 2) <= R1)
                    continue;
                kw[(size_t)i * nx + j].re = f[(size_t)i * n + j];
            }
        cfft_2d(&px, &py, kw, 0, 0, n, 0);
        /* this node's share of the (mirror-extended) texture */
        memset(tw, 0, sizeof(cpx) * nxy);
        for (int y = 0; y < eh; y++) {
            int yy = mirror(y - Rf, h);
            for (int x = 0; x < ew; x++) {
                size_t si = (size_t)yy * w + mirror(x - Rf, w);
                double wt = 1.0;
                if (kidx) {
                    long q = kidx[si];
                    if (exact) {
                        wt = q == node[g];
                    } else {
                        long a = g > 0 ? node[g - 1] : node[g], c = g + 1 < nn ? node[g + 1] : node[g];
                        if (q == node[g])
                            wt = 1.0;
                        else if (q > a && q < node[g])
                            wt = (double)(q - a) / (node[g] - a);
                        else if (q > node[g] && q < c)
                            wt = (double)(c - q) / (c - node[g]);
                        else
                            wt = 0.0;
                    }
                }
                tw[(size_t)y * nx + x].re = wt * o[si];
            }
        }
        cfft_2d(&px, &py, tw, 0, 0, eh, 0);
        for (size_t k = 0; k < nxy; k++) {
            double re = tw[k].re * kw[k].re - tw[k].im * kw[k].im;
            double im = tw[k].re * kw[k].im + tw[k].im * kw[k].re;
            acc[k].re += re;
            acc[k].im += im;
        }
        progress(label, g + 1, nn + 1);
    }
    /* only rows [2Rf, 2Rf + h) are read back */
    cfft_2d(&px, &py, acc, 1, 2 * Rf, 2 * Rf + h, 1);
    progress(label, nn + 1, nn + 1);
    const double norm = 1.0 / (double)nxy;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            out[(size_t)y * w + x] += (float)(acc[(size_t)(y + 2 * Rf) * nx + x + 2 * Rf].re * norm);
    cfft_free(&px);
    cfft_free(&py);
    free(acc);
    free(tw);
    free(kw);
    free(node);
}
