/* dhpsf-sim design: the phase element and its report. */
#include "sim.h"

/* PSFs across the range as a strip (columns: depths), one row per
 * wavelength, each tile scaled to its own peak. */
static void write_montage(psf_model *m, const double *lambdas, int nl, int cols, const char *path)
{
    const int T = 72, n = m->cgh.n;
    int W = T * cols, H = T * nl;
    float *v = xcalloc((size_t)W * H, sizeof(float));
    char err[512];
    for (int r = 0; r < nl; r++) {
        psf_prepare(m, lambdas[r]);
        for (int k = 0; k < cols; k++) {
            double z = m->op.znear_mm + (m->op.zfar_mm - m->op.znear_mm) * k / (cols - 1), mx = 0.0;
            pupil_psf(&m->pupil, z, 0.0, 0.0, m->buf);
            for (int i = 0; i < n * n; i++)
                mx = m->buf[i] > mx ? m->buf[i] : mx;
            for (int i = 1; i < T - 1; i++)
                for (int j = 1; j < T - 1; j++) {
                    int sy = i - T / 2 + n / 2, sx = j - T / 2 + n / 2;
                    if (sy >= 0 && sy < n && sx >= 0 && sx < n)
                        v[(size_t)(r * T + i) * W + k * T + j] = (float)(m->buf[(size_t)sy * n + sx] / mx);
                }
        }
    }
    if (preview_image_png(path, v, W, H, 1, 0.0f, 1.0f, err, sizeof err) != 0)
        die("%s", err);
    free(v);
}

int cmd_design(int argc, char **argv)
{
    psf_model m;
    psf_model_default(&m);
    const char *out = NULL, *wls = "625,540,465";
    long nz = 33;
    double wl[3];
    opt_table t = {.n = 0, .cmd = "design"};
    opt_add(&t, "out", OPT_STR, &out, 0, 0);
    opt_add(&t, "report-planes", OPT_INT, &nz, 3, 10000);
    opt_add(&t, "wavelengths", OPT_STR, &wls, 0, 0);
    opt_add_psf(&t, &m);
    opt_parse(&t, argc, argv, 2, NULL, 0);
    if (!out)
        die("design: --out DIR is required");
    if (m.cgh_path || opt_was_set(&t, "psf"))
        die("design: --cgh/--psf do not apply (design writes DIR/cgh.pfm)");
    psf_check(&t, &m);
    parse_wavelengths(wls, wl);
    mkdir_p(out);

    char err[1024], path[4096];
    cgh_report rep;
    if (cgh_design(&m.cgh, &m.op, design_progress, &rep, err, sizeof err) != 0)
        die("%s", err);
    m.op = m.cgh.op;
    m.have_cgh = 1;
    m.buf = xmalloc(sizeof(double) * (size_t)m.cgh.n * m.cgh.n);

    join(path, sizeof path, out, "design.csv");
    FILE *csv = xfopen(path);
    if (cgh_evaluate(&m.cgh, m.op.lambda_nm, (int)nz, &rep, csv, err, sizeof err) != 0)
        die("%s", err);
    cgh_report rc[3];
    for (int c = 0; c < 3; c++) {
        rc[c] = rep;
        /* the rows of the colour planes follow the design wavelength's, header-less */
        FILE *tmp = tmpfile();
        if (cgh_evaluate(&m.cgh, wl[c], (int)nz, &rc[c], tmp, err, sizeof err) != 0)
            die("%s", err);
        if (tmp) {
            char line[256];
            rewind(tmp);
            if (fgets(line, sizeof line, tmp)) /* the header */
                while (fgets(line, sizeof line, tmp))
                    fputs(line, csv);
            fclose(tmp);
        }
    }
    xfclose(csv, path);
    join(path, sizeof path, out, "cgh.pfm");
    if (cgh_save(&m.cgh, path, &rep, err, sizeof err) != 0)
        die("%s", err);
    double lam[4] = {m.op.lambda_nm, wl[0], wl[1], wl[2]};
    join(path, sizeof path, out, "psf_montage.png");
    write_montage(&m, lam, 4, 9, path);

    const optics_params *op = &m.op;
    double um = op->pixel_um, rl = 1.22 * op->lambda_nm * 1e-3 * op->fnum / um;
    join(path, sizeof path, out, "design.txt");
    FILE *rf = xfopen(path);
    for (int pass = 0; pass < 2; pass++) {
        FILE *f = pass == 0 ? stdout : rf;
        fprintf(f, "element: phase-only, %.1f samples across the %.3g mm pupil (nfft %d), oversized %.2fx\n",
                2 * m.cgh.radius, 2 * optics_aperture_mm(op), op->nfft, op->oversize);
        fprintf(f, "optics: f %.4g mm, F/%.3g, %.3g um pixels, focus %.5g mm, design %.5g nm, range %.5g..%.5g mm\n",
                op->focal_mm, op->fnum, um, op->z0_mm, op->lambda_nm, op->znear_mm, op->zfar_mm);
        fprintf(f, "defocus over the range: %.2f .. %.2f rad at the pupil edge (W20 %.3f .. %.3f um)\n",
                optics_defocus_rad(op, op->znear_mm, op->lambda_nm), optics_defocus_rad(op, op->zfar_mm, op->lambda_nm),
                optics_defocus_rad(op, op->znear_mm, op->lambda_nm) * op->lambda_nm * 1e-3 / (2 * PI),
                optics_defocus_rad(op, op->zfar_mm, op->lambda_nm) * op->lambda_nm * 1e-3 / (2 * PI));
        fprintf(f,
                "start: Gauss-Laguerre (p,l) = (0,2) (1,4) (2,6) (3,8) (4,10), equal energy, waist %.3f pupil radii\n",
                m.cgh.waist);
        fprintf(f,
                "multi-plane Gerchberg-Saxton: %d planes, %d iterations, window >= %.2g of the peak, push %.2g: "
                "%.1f%% -> %.1f%% of the light in the windows, %.2f s\n",
                op->planes, op->iters, op->window, op->push, 100 * rep.gs_start, 100 * rep.gs_end, rep.seconds);
        fprintf(f,
                "rotation: %.1f deg over %.5g..%.5g mm (%.3f deg/mm mean, %.3f deg/mm at %.5g mm), straight-line RMS "
                "%.2f deg\n",
                rep.rotation_deg, op->znear_mm, op->zfar_mm, rep.rotation_deg / (op->zfar_mm - op->znear_mm),
                rep.rate_deg_mm, op->z0_mm, rep.lin_rms_deg);
        fprintf(f, "lobe separation: %.2f px = %.1f um at %.5g mm; %.2f .. %.2f px over the range\n", rep.sep_focus_px,
                rep.sep_focus_px * um, op->z0_mm, rep.sep_min_px, rep.sep_max_px);
        fprintf(f,
                "two main lobes (discs of 1.22 lambda F# = %.2f px): %.1f%% of the energy at %.5g mm, min %.1f%%, mean "
                "%.1f%% (a clear pupil's Airy disc: %.1f%%)\n",
                rl, 100 * rep.share_focus, op->z0_mm, 100 * rep.share_min, 100 * rep.share_mean, 100 * rep.clear_share);
        fprintf(f, "brightest pixel: at least %.3f of the clear lens's in-focus peak over the range\n",
                rep.peak_ratio_min);
        for (int c = 0; c < 3; c++)
            fprintf(f,
                    "at %.0f nm (%s): rotation %.1f deg, separation %.2f px at focus (%.2f .. %.2f), lobes %.1f%% at "
                    "focus, min %.1f%%\n",
                    wl[c], channel_names[c], rc[c].rotation_deg, rc[c].sep_focus_px, rc[c].sep_min_px, rc[c].sep_max_px,
                    100 * rc[c].share_focus, 100 * rc[c].share_min);
    }
    xfclose(rf, path);
    printf("wrote %s/cgh.pfm (phase, radians), cgh.txt, cgh.pgm, cgh.png, design.txt, design.csv, "
           "psf_montage.png\n",
           out);
    psf_release(&m);
    return 0;
}
