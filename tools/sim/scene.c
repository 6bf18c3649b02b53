/* dhpsf-sim scene: a coded image with its ground truth (depth, all-in-focus target). */
#include "sim.h"

/* Bilinear demosaic of an RGGB mosaic (PGM) into a PPM at the same maxval:
 * every missing sample is the mean of the same colour's samples in its 3×3
 * neighbourhood, the textbook reference a coded Bayer frame is judged by. */
static void demosaic_rggb(const char *in, const char *out)
{
    img_t m;
    read_pnm(in, &m);
    if (m.channels != 1)
        die("%s: expected a grey mosaic", in);
    int w = m.width, h = m.height;
    size_t n = (size_t)w * h;
    float *pl[3];
    for (int c = 0; c < 3; c++)
        pl[c] = xmalloc(sizeof(float) * n);
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            for (int c = 0; c < 3; c++) {
                double s = 0.0;
                int k = 0;
                for (int dy = -1; dy <= 1; dy++)
                    for (int dx = -1; dx <= 1; dx++) {
                        int yy = y + dy, xx = x + dx;
                        if (yy < 0 || yy >= h || xx < 0 || xx >= w)
                            continue;
                        int cc = (yy & 1) == 0 ? ((xx & 1) == 0 ? 0 : 1) : ((xx & 1) == 0 ? 1 : 2);
                        if (cc != c)
                            continue;
                        size_t i = (size_t)yy * w + xx;
                        double v = m.bytes == 1 ? ((uint8_t *)m.data)[i] : ((uint16_t *)m.data)[i];
                        if (dx == 0 && dy == 0) { /* a sample of its own: no interpolation */
                            s = v;
                            k = 1;
                            dy = dx = 2;
                            break;
                        }
                        s += v;
                        k++;
                    }
                pl[c][(size_t)y * w + x] = (float)(k ? s / k : 0.0);
            }
    write_pnm(out, pl, 3, w, h, m.maxval);
    for (int c = 0; c < 3; c++)
        free(pl[c]);
    img_free(&m);
}

/* What `dhpsf-sim scene` was asked for. */
typedef struct {
    const char *out, *texture, *shape, *bayer, *wls;
    long size[2], bits, seed, bands, flat, near_r, far_step;
    double znear, zfar, photons, read_noise, background;
    double lo, hi, hurst, period, flat_size, period_angle, lambda, wl[3];
    int rgb, tex_file;
} scene_opts;

/* The options, checked; m gets the PSF model's. */
static void scene_options(scene_opts *s, psf_model *m, int argc, char **argv)
{
    *s = (scene_opts){.texture = "leaves", .shape = "steps", .wls = "625,540,465", .size = {512, 512},
                      .bits = 8, .seed = 1, .bands = 4, .near_r = 24, .far_step = 10, .znear = 960.0,
                      .zfar = 1040.0, .photons = 1800.0, .read_noise = 2.0, .lo = 0.05, .hi = 0.95,
                      .hurst = 0.4, .period = 16.0, .flat_size = 0.35, .period_angle = 20.0};
    opt_table t = {.n = 0, .cmd = "scene"};
    opt_add(&t, "out", OPT_STR, &s->out, 0, 0);
    opt_add(&t, "size", OPT_WXH, s->size, 16, 16384);
    opt_add(&t, "texture", OPT_STR, &s->texture, 0, 0);
    opt_add(&t, "shape", OPT_STR, &s->shape, 0, 0);
    opt_add(&t, "bands", OPT_INT, &s->bands, 1, 64);
    opt_add(&t, "z-near", OPT_DBL, &s->znear, 1.0, 1e6);
    opt_add(&t, "z-far", OPT_DBL, &s->zfar, 1.0, 1e6);
    opt_add(&t, "photons", OPT_DBL, &s->photons, 1e-3, 1e9);
    opt_add(&t, "background", OPT_DBL, &s->background, 0.0, 1e9);
    opt_add(&t, "read-noise", OPT_DBL, &s->read_noise, 0.0, 1e6);
    opt_add(&t, "contrast-lo", OPT_DBL, &s->lo, 0.0, 1.0);
    opt_add(&t, "contrast-hi", OPT_DBL, &s->hi, 0.0, 1.0);
    opt_add(&t, "hurst", OPT_DBL, &s->hurst, 0.0, 2.0);
    opt_add(&t, "period", OPT_DBL, &s->period, 2.0, 4096.0);
    opt_add(&t, "period-angle", OPT_DBL, &s->period_angle, -360.0, 360.0);
    opt_add(&t, "flat", OPT_INT, &s->flat, 0, 16);
    opt_add(&t, "flat-size", OPT_DBL, &s->flat_size, 0.01, 1.0);
    opt_add(&t, "bits", OPT_INT, &s->bits, 8, 16);
    opt_add(&t, "seed", OPT_INT, &s->seed, 0, 2147483647.0);
    opt_add(&t, "rgb", OPT_FLAG, &s->rgb, 0, 0);
    opt_add(&t, "bayer", OPT_STR, &s->bayer, 0, 0);
    opt_add(&t, "wavelength", OPT_DBL, &s->lambda, 200.0, 3000.0);
    opt_add(&t, "wavelengths", OPT_STR, &s->wls, 0, 0);
    opt_add(&t, "near-radius", OPT_INT, &s->near_r, 2, 1000);
    opt_add(&t, "far-step", OPT_INT, &s->far_step, 1, 1000);
    opt_add_psf(&t, m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!s->out)
        die("scene: --out DIR is required");
    if (s->bits != 8 && s->bits != 10 && s->bits != 12 && s->bits != 16)
        die("--bits: expected 8, 10, 12 or 16, got %ld", s->bits);
    s->tex_file = ends_with(s->texture, ".pgm") || ends_with(s->texture, ".ppm");
    if (!s->tex_file && strcmp(s->texture, "leaves") && strcmp(s->texture, "noise") && strcmp(s->texture, "text") &&
        strcmp(s->texture, "periodic"))
        die("--texture: expected leaves, noise, text, periodic or a .pgm/.ppm file, got '%s'", s->texture);
    if (!ends_with(s->shape, ".pfm") && strcmp(s->shape, "steps") && strcmp(s->shape, "slant") &&
        strcmp(s->shape, "sphere"))
        die("--shape: expected steps, slant, sphere or a .pfm depth map (mm), got '%s'", s->shape);
    if (s->zfar < s->znear)
        die("scene: --z-far (%g) must not be below --z-near (%g)", s->zfar, s->znear);
    if (s->hi < s->lo)
        die("scene: --contrast-hi must not be below --contrast-lo");
    if (s->bayer && strcmp(s->bayer, "RGGB") != 0)
        die("--bayer: only RGGB is simulated, got '%s'", s->bayer);
    if (s->bayer)
        s->rgb = 1;
    psf_check(&t, m);
    if ((s->rgb || s->lambda > 0) && m->kind != PSF_OPTICS)
        die("scene: colour and --wavelength need the optics model (the two-lobe PSF has no wavelength)");
    if (s->rgb && s->lambda > 0)
        die("scene: --wavelength sets the grey scene's wavelength; colour scenes use --wavelengths");
    parse_wavelengths(s->wls, s->wl);
}

/* The object: texture planes mapped into [lo, hi] of full scale (headroom
 * for noise), with the flat regions' mask (NULL without --flat). */
static void scene_object(const scene_opts *s, float **o, int nch, int w, int h, unsigned char **flat_mask)
{
    size_t n = (size_t)w * h;
    for (int c = 0; c < nch; c++)
        o[c] = xmalloc(sizeof(float) * n);
    rng_t rt;
    rng_seed(&rt, (uint64_t)s->seed, 0x5445585400000000ULL);
    if (s->tex_file)
        texture_file(s->texture, o, nch, w, h);
    else if (strcmp(s->texture, "leaves") == 0)
        texture_leaves(o, nch, w, h, &rt);
    else if (strcmp(s->texture, "noise") == 0)
        texture_noise_planes(o, nch, w, h, mix64((uint64_t)s->seed + 0x4E4F495345ULL), s->hurst);
    else if (strcmp(s->texture, "periodic") == 0)
        texture_periodic(o, nch, w, h, s->period, s->period_angle, &rt);
    else
        texture_text(o, nch, w, h, &rt);
    *flat_mask = NULL;
    if (s->flat > 0) {
        rng_t rf;
        rng_seed(&rf, (uint64_t)s->seed, 0x464C415400000000ULL);
        *flat_mask = xmalloc(n);
        flat_regions(o, nch, w, h, s->flat, s->flat_size, &rf, *flat_mask);
    }
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            o[c][i] = (float)(s->lo + (s->hi - s->lo) * o[c][i]);
}

/* The 0.5 mm depth quanta of the map: kidx[i] = pixel i's quantum − qlo,
 * used[q] = 1 for the quanta present; returns their count. */
static long depth_quanta(const float *z, size_t n, long *qlo_out, int32_t **kidx_out, int32_t **used_out)
{
    long qlo = lround(z[0] * 2.0), qhi = qlo;
    for (size_t i = 0; i < n; i++) {
        long q = lround(z[i] * 2.0);
        qlo = q < qlo ? q : qlo;
        qhi = q > qhi ? q : qhi;
    }
    long nk = qhi - qlo + 1;
    int32_t *kidx = xmalloc(sizeof(int32_t) * n), *used = xcalloc((size_t)nk, sizeof(int32_t));
    for (size_t i = 0; i < n; i++) {
        kidx[i] = (int32_t)(lround(z[i] * 2.0) - qlo);
        used[kidx[i]] = 1;
    }
    *qlo_out = qlo;
    *kidx_out = kidx;
    *used_out = used;
    return nk;
}

/* The optics: per channel, the coded image (img) and the lens without the
 * element, every depth in focus (af), in photons per full scale; the grey
 * scene at `lambda` (default: design), colour at the three wavelengths,
 * each through the same element. chl gets the wavelengths rendered; returns
 * the exact-kernel radius R. */
static int scene_optics(psf_model *m, const scene_opts *s, float *const *o, int nch, int w, int h, const int32_t *kidx,
                        long qlo, long nk, const int32_t *used, float **img, float **af, double chl[3])
{
    size_t n = (size_t)w * h;
    int R = 0;
    chl[0] = s->lambda;
    chl[1] = chl[2] = 0;
    if (s->rgb)
        memcpy(chl, s->wl, sizeof s->wl);
    if (m->kind == PSF_OPTICS) {
        psf_prepare(m, chl[0]);
        R = (int)(s->near_r < m->cgh.n / 2 - 1 ? s->near_r : m->cgh.n / 2 - 1);
    } else {
        R = psf_support(m, qlo / 2.0, (qlo + nk - 1) / 2.0);
    }
    int K = 2 * R + 1;
    for (int c = 0; c < nch; c++) {
        char what[64];
        psf_prepare(m, chl[c]);
        chl[c] = m->kind == PSF_OPTICS ? m->lambda_nm : 0.0;
        img[c] = xmalloc(sizeof(float) * n);
        af[c] = xmalloc(sizeof(float) * n);
        snprintf(what, sizeof what, "coded image%s%s", s->rgb ? " " : "", s->rgb ? channel_names[c] : "");
        if (m->kind == PSF_OPTICS) {
            form_optics(m, o[c], kidx, qlo, nk, used, w, h, R, s->far_step, img[c], what);
            snprintf(what, sizeof what, "all-in-focus image%s%s", s->rgb ? " " : "", s->rgb ? channel_names[c] : "");
            form_optics(m, o[c], NULL, qlo, nk, used, w, h, R, s->far_step, af[c], what);
            continue;
        }
        float **kern = render_kernels(m, qlo, nk, used, R);
        form_image(o[c], kidx, w, h, kern, R, img[c], what);
        for (long q = 0; q < nk; q++)
            free(kern[q]);
        free(kern);
        /* the lens without the element, every depth in focus */
        float *fk = xmalloc(sizeof(float) * (size_t)K * K);
        psf_render_focus(m, R, R, fk, K, K);
        double sum = 0.0;
        for (int i = 0; i < K * K; i++)
            sum += fk[i];
        for (int i = 0; i < K * K; i++)
            fk[i] = (float)(fk[i] / sum);
        snprintf(what, sizeof what, "all-in-focus image");
        form_image(o[c], NULL, w, h, &fk, R, af[c], what);
        free(fk);
    }
    return R;
}

/* The sensor: shot noise on the expected photon count, read noise on top,
 * then DN, in img (and the RGGB mosaic, *mosaic, with --bayer); af without
 * noise. Returns the mean signal over its noise. */
static double scene_sensor(const scene_opts *s, float **img, float **af, int nch, int w, int h, double gain,
                           float **mosaic_out)
{
    size_t n = (size_t)w * h;
    rng_t rn;
    rng_seed(&rn, (uint64_t)s->seed, 0x4E4F495300000000ULL);
    float *mosaic = NULL;
    double mean_e = 0.0, photons = s->photons, background = s->background, read_noise = s->read_noise;
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            mean_e += photons * img[c][i] / ((double)n * nch);
    if (s->bayer) {
        /* RGGB: R at (even row, even col), B at (odd, odd), G elsewhere;
         * each photosite samples its own channel's image. */
        mosaic = xmalloc(sizeof(float) * n);
        for (int y = 0; y < h; y++)
            for (int x = 0; x < w; x++) {
                size_t i = (size_t)y * w + x;
                int c = (y & 1) == 0 ? ((x & 1) == 0 ? 0 : 1) : ((x & 1) == 0 ? 1 : 2);
                double e = rng_poisson(&rn, photons * img[c][i] + background) + read_noise * rng_gauss(&rn);
                mosaic[i] = (float)(e * gain);
            }
    }
    /* The full-colour (or grey) coded image; with a mosaic, this is what
     * three sensors would record, a reference for PSNR. */
    rng_t rn2;
    rng_seed(&rn2, (uint64_t)s->seed, s->bayer ? 0x4E4F495300000001ULL : 0x4E4F495300000000ULL);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++) {
            rng_t *rr = s->bayer ? &rn2 : &rn;
            double e = rng_poisson(rr, photons * img[c][i] + background) + read_noise * rng_gauss(rr);
            img[c][i] = (float)(e * gain);
        }
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            af[c][i] = (float)((photons * af[c][i] + background) * gain);
    *mosaic_out = mosaic;
    return (mean_e + 0.0) / sqrt(mean_e + background + read_noise * read_noise);
}

/* params.txt: how the scene was made. */
static void scene_params(const char *path, const scene_opts *s, psf_model *m, int w, int h, int nch,
                         const double chl[3], double snr, double gain, int R)
{
    int K = 2 * R + 1;
    FILE *pf = xfopen(path);
    fprintf(pf, "kind scene\nseed %ld\nsize %dx%d\ntexture %s\nshape %s\n", s->seed, w, h, s->texture, s->shape);
    if (strcmp(s->shape, "steps") == 0)
        fprintf(pf, "bands %ld\n", s->bands);
    if (strcmp(s->texture, "periodic") == 0)
        fprintf(pf, "period %.6g px at %.6g deg\n", s->period, s->period_angle);
    if (s->flat)
        fprintf(pf, "flat_regions %ld (flat.pgm)\n", s->flat);
    fprintf(pf, "z_near %.6g mm\nz_far %.6g mm\nz_quantum 0.5 mm\n", s->znear, s->zfar);
    fprintf(pf, "channels %s\n",
            s->bayer ? "RGB, Bayer RGGB mosaic in coded.pgm (bilinear demosaic in "
                       "coded_demosaic.ppm), three-sensor RGB in coded_rgb.ppm"
            : s->rgb ? "RGB"
                     : "grey");
    if (m->kind == PSF_OPTICS) {
        fprintf(pf, "wavelengths");
        for (int c = 0; c < nch; c++)
            fprintf(pf, " %.6g", chl[c]);
        fprintf(pf, " nm\n");
    }
    fprintf(pf, "photons %.6g at full scale\nbackground %.6g photons/px\nread_noise %.6g e\n", s->photons,
            s->background, s->read_noise);
    fprintf(pf, "snr_mean %.4g (mean signal over its noise)\n", snr);
    fprintf(pf, "texture_range %.6g .. %.6g of full scale\nbits %ld\ngain %.6g DN/photon\n", s->lo, s->hi, s->bits,
            gain);
    if (m->kind == PSF_OPTICS)
        fprintf(pf,
                "psf_field %dx%d (exact within %d px for every 0.5 mm step, the rest by FFT, nodes every %.3g mm)\n",
                m->cgh.n, m->cgh.n, R, s->far_step / 2.0);
    else
        fprintf(pf, "kernel %dx%d\n", K, K);
    psf_describe(pf, m);
    xfclose(pf, path);
}

int cmd_scene(int argc, char **argv)
{
    psf_model m;
    scene_opts s;
    psf_model_default(&m);
    scene_options(&s, &m, argc, argv);

    int w = (int)s.size[0], h = (int)s.size[1], nch = s.rgb ? 3 : 1;
    if (s.tex_file) { /* the file decides the size */
        img_t probe;
        read_pnm(s.texture, &probe);
        w = probe.width;
        h = probe.height;
        img_free(&probe);
    }
    if (s.bayer && (w % 2 || h % 2))
        die("scene: a Bayer mosaic needs even sides, got %dx%d", w, h);
    size_t n = (size_t)w * h;
    int maxval = (1 << s.bits) - 1;
    double gain = maxval / s.photons; /* DN per photon: `photons` is full scale */
    double t0 = tool_now();

    float *o[3] = {NULL, NULL, NULL}, *img[3] = {NULL, NULL, NULL}, *af[3] = {NULL, NULL, NULL}, *mosaic;
    unsigned char *flat_mask;
    scene_object(&s, o, nch, w, h, &flat_mask);
    float *z = xmalloc(sizeof(float) * n);
    depth_map(z, w, h, s.shape, s.znear, s.zfar, s.bands);
    long qlo;
    int32_t *kidx, *used;
    long nk = depth_quanta(z, n, &qlo, &kidx, &used);
    double chl[3];
    int R = scene_optics(&m, &s, o, nch, w, h, kidx, qlo, nk, used, img, af, chl);
    int K = 2 * R + 1;
    double snr = scene_sensor(&s, img, af, nch, w, h, gain, &mosaic);

    mkdir_p(s.out);
    char path[4096], err[512];
    const char *ext = nch == 3 ? "ppm" : "pgm", *codedname = s.bayer ? "coded_rgb" : "coded";
    char name[64];
    if (s.bayer) {
        char dm[4096];
        join(path, sizeof path, s.out, "coded.pgm");
        write_pgm(path, mosaic, w, h, maxval);
        join(dm, sizeof dm, s.out, "coded_demosaic.ppm");
        demosaic_rggb(path, dm);
    }
    snprintf(name, sizeof name, "%s.%s", codedname, ext);
    join(path, sizeof path, s.out, name);
    write_pnm(path, img, nch, w, h, maxval);
    snprintf(name, sizeof name, "allfocus.%s", ext);
    join(path, sizeof path, s.out, name);
    write_pnm(path, af, nch, w, h, maxval);
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++)
            af[c][i] = (float)((s.photons * o[c][i] + s.background) * gain);
    snprintf(name, sizeof name, "texture.%s", ext);
    join(path, sizeof path, s.out, name);
    write_pnm(path, af, nch, w, h, maxval);
    join(path, sizeof path, s.out, "truth_depth.pfm");
    if (pfm_write(path, z, w, h, 1, err, sizeof err) != 0)
        die("%s", err);
    if (flat_mask) {
        for (size_t i = 0; i < n; i++)
            af[0][i] = flat_mask[i] ? 255.0f : 0.0f;
        join(path, sizeof path, s.out, "flat.pgm");
        write_pgm(path, af[0], w, h, 255);
    }
    join(path, sizeof path, s.out, "params.txt");
    scene_params(path, &s, &m, w, h, nch, chl, snr, gain, R);

    char kdesc[96];
    if (m.kind == PSF_OPTICS)
        snprintf(kdesc, sizeof kdesc, "PSF field %dx%d (exact within %d px)", m.cgh.n, m.cgh.n, R);
    else
        snprintf(kdesc, sizeof kdesc, "two-lobe kernel %dx%d", K, K);
    printf("scene %dx%d %s, %s on %s, z %.6g..%.6g mm, SNR %.1f at the mean, %s, %.2f s\n", w, h,
           s.bayer ? "Bayer RGGB"
           : s.rgb ? "RGB"
                   : "grey",
           s.texture, s.shape, s.znear, s.zfar, snr, kdesc, tool_now() - t0);

    for (int c = 0; c < nch; c++) {
        free(o[c]);
        free(img[c]);
        free(af[c]);
    }
    free(mosaic);
    free(flat_mask);
    free(used);
    free(kidx);
    free(z);
    psf_release(&m);
    return 0;
}
