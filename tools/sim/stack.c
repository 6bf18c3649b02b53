/* dhpsf-sim stack: point-source calibration stacks (grey or per colour). */
#include "sim.h"

typedef struct {
    double z0, z1, step, photons, background, read_noise, jitter;
    long size[2], frames, seed;
} stack_opts;

/* One stack at the model's current wavelength into dir. */
static void write_stack(psf_model *m, const stack_opts *so, const char *dir, const char *channel)
{
    int w = (int)so->size[0], h = (int)so->size[1];
    long nz = (long)floor((so->z1 - so->z0) / so->step + 1e-9) + 1;
    mkdir_p(dir);
    size_t npx = (size_t)w * (size_t)h;
    float *psf = xmalloc(sizeof(float) * npx);
    float *acc = xmalloc(sizeof(float) * npx);

    /* One gain for the whole stack so that brightness is comparable across z:
     * the brightest pixel the PSF reaches over the stack (two-lobe: half the
     * in-focus lobe), with headroom for noise. */
    float kmax = 0.0f;
    if (m->kind == PSF_OPTICS) {
        for (long k = 0; k < nz; k++) {
            psf_render(m, so->z0 + k * so->step, w / 2, h / 2, psf, w, h);
            for (size_t i = 0; i < npx; i++)
                kmax = psf[i] > kmax ? psf[i] : kmax;
        }
    } else {
        psf_render_focus(m, w / 2, h / 2, psf, w, h);
        for (size_t i = 0; i < npx; i++)
            kmax = psf[i] > kmax ? psf[i] : kmax;
        kmax *= 0.5f;
    }
    double peak = so->photons * kmax + so->background;
    double gain = 0.6 * 65535.0 / peak;

    char path[4096], name[64];
    join(path, sizeof path, dir, "stack.csv");
    FILE *csv = xfopen(path);
    fprintf(csv, "file,z_mm\n");
    char tpath[4096];
    join(tpath, sizeof tpath, dir, "psf_truth.csv");
    FILE *truth = xfopen(tpath);
    fprintf(truth, "file,z_mm,theta_deg,p_px,sigma_px,cx_px,cy_px\n");

    for (long k = 0; k < nz; k++) {
        double z = so->z0 + k * so->step;
        rng_t r;
        rng_seed(&r, (uint64_t)so->seed, 0x5354000000000000ULL + (uint64_t)k);
        double cx = w / 2 + so->jitter * (2.0 * rng_uniform(&r) - 1.0);
        double cy = h / 2 + so->jitter * (2.0 * rng_uniform(&r) - 1.0);
        psf_render(m, z, cx, cy, psf, w, h);
        memset(acc, 0, sizeof(float) * npx);
        for (long f = 0; f < so->frames; f++)
            for (size_t i = 0; i < npx; i++) {
                double lam = so->photons * psf[i] + so->background;
                acc[i] += (float)(rng_poisson(&r, lam) + so->read_noise * rng_gauss(&r));
            }
        for (size_t i = 0; i < npx; i++)
            acc[i] = (float)(acc[i] / so->frames * gain);
        snprintf(name, sizeof name, "psf_%06.1f.pgm", z);
        join(path, sizeof path, dir, name);
        write_pgm(path, acc, w, h, 65535);
        fprintf(csv, "%s,%.3f\n", name, z);
        double th, p;
        psf_geometry(m, z, &th, &p);
        if (m->kind == PSF_OPTICS)
            fprintf(truth, "%s,%.3f,%.4f,%.4f,nan,%.4f,%.4f\n", name, z, th, p, cx, cy);
        else
            fprintf(truth, "%s,%.3f,%.4f,%.4f,%.4f,%.4f,%.4f\n", name, z, th, p, m->sigma, cx, cy);
        progress("stack", k + 1, nz);
    }
    join(path, sizeof path, dir, "stack.csv");
    xfclose(csv, path);
    xfclose(truth, tpath);

    join(path, sizeof path, dir, "params.txt");
    FILE *pf = xfopen(path);
    fprintf(pf, "kind stack\nseed %ld\nsize %dx%d\nplanes %ld (z %.6g .. %.6g step %.6g mm)\n", so->seed, w, h, nz,
            so->z0, so->z0 + (nz - 1) * so->step, so->step);
    if (m->kind == PSF_OPTICS)
        fprintf(pf, "channel %s\nwavelength %.6g nm\n", channel ? channel : "grey", m->lambda_nm);
    fprintf(pf, "frames %ld (averaged)\nphotons %.6g per frame\nbackground %.6g photons/px\n", so->frames, so->photons,
            so->background);
    fprintf(pf, "read_noise %.6g e\ngain %.6g DN/photon\njitter %.6g px\n", so->read_noise, gain, so->jitter);
    psf_describe(pf, m);
    xfclose(pf, path);
    free(psf);
    free(acc);
}

int cmd_stack(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    stack_opts so = {.z0 = 950.0,
                     .z1 = 1050.0,
                     .step = 5.0,
                     .photons = 20000.0,
                     .background = 5.0,
                     .read_noise = 2.0,
                     .jitter = 1.0,
                     .size = {128, 128},
                     .frames = 10,
                     .seed = 1};
    const char *out = NULL, *channel = NULL, *wls = "625,540,465";
    double lambda = 0.0, wl[3];
    int rgb = 0;
    opt_table t = {.n = 0, .cmd = "stack"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "z0", OPT_DBL, &so.z0, 1.0, 1e6);
    opt_add(&t, "z1", OPT_DBL, &so.z1, 1.0, 1e6);
    opt_add(&t, "step", OPT_DBL, &so.step, 1e-3, 1e6);
    opt_add(&t, "size", OPT_WXH, so.size, 16, 8192);
    opt_add(&t, "frames", OPT_INT, &so.frames, 1, 10000);
    opt_add(&t, "photons", OPT_DBL, &so.photons, 1.0, 1e12);
    opt_add(&t, "background", OPT_DBL, &so.background, 0.0, 1e9);
    opt_add(&t, "read-noise", OPT_DBL, &so.read_noise, 0.0, 1e6);
    opt_add(&t, "jitter", OPT_DBL, &so.jitter, 0.0, 1000.0);
    opt_add(&t, "seed", OPT_INT, &so.seed, 0, 2147483647.0);
    opt_add(&t, "wavelength", OPT_DBL, &lambda, 200.0, 3000.0);
    opt_add(&t, "channel", OPT_STR, &channel, 0, 0);
    opt_add(&t, "rgb", OPT_FLAG, &rgb, 0, 0);
    opt_add(&t, "wavelengths", OPT_STR, &wls, 0, 0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("stack: --out DIR is required");
    if (so.z1 < so.z0)
        die("stack: --z1 (%g) must not be below --z0 (%g)", so.z1, so.z0);
    psf_check(&t, &m);
    if ((rgb || channel || lambda > 0) && m.kind != PSF_OPTICS)
        die("stack: --rgb/--channel/--wavelength need the optics model (the two-lobe PSF has no wavelength)");
    if (rgb + (channel != NULL) + (lambda > 0) > 1)
        die("stack: give one of --rgb, --channel, --wavelength");
    parse_wavelengths(wls, wl);
    long nz = (long)floor((so.z1 - so.z0) / so.step + 1e-9) + 1;
    if (nz > 100000)
        die("stack: %ld planes is too many (check --step)", nz);

    if (rgb) {
        char dir[4096];
        mkdir_p(out);
        for (int c = 0; c < 3; c++) {
            psf_prepare(&m, wl[c]);
            join(dir, sizeof dir, out, channel_names[c]);
            write_stack(&m, &so, dir, channel_names[c]);
        }
        join(dir, sizeof dir, out, "channels.csv");
        FILE *f = xfopen(dir);
        fprintf(f, "channel,lambda_nm,stack\n");
        for (int c = 0; c < 3; c++)
            fprintf(f, "%s,%.6g,%s/stack.csv\n", channel_names[c], wl[c], channel_names[c]);
        xfclose(f, dir);
    } else {
        if (channel)
            lambda = wl[channel_index(channel)];
        psf_prepare(&m, lambda);
        write_stack(&m, &so, out, channel);
    }
    psf_release(&m);
    return 0;
}
