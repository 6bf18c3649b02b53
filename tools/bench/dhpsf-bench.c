/* make bench: timing of the float pipeline on a 1024×1024 frame, M = 256,
 * q = 4, one core. Prints one "name value unit" per line. Best of several
 * runs, so a busy machine inflates less. fft_only_ms replays exactly the
 * transforms the one-plane depth + restore pass performs (same counts, same
 * sizes, same buffers), which is why this tool looks at the internals. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "dhpsf/dhpsf.h"
#include "internal.h"

#define W 1024
#define H 1024
#define RUNS 5

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static unsigned long long rng = 0x9e3779b97f4a7c15ull;
static float urand(void)
{
    rng ^= rng << 13; rng ^= rng >> 7; rng ^= rng << 17;
    return (float)((rng >> 11) * (1.0 / 9007199254740992.0));
}

static dhpsf_ctx *make_ctx(int planes, int depth_only, const dhpsf_calib *cal, size_t *bytes)
{
    dhpsf_config cfg;
    dhpsf_ctx *ctx = NULL;
    void *ws;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = W; cfg.planes = planes; cfg.depth_only = depth_only;
    cfg.tile_w = cfg.tile_h = 256; cfg.q = 4;
    *bytes = dhpsf_workspace_size(&cfg, cal);
    if (posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, *bytes) != 0) ws = NULL;
    if (!ws || dhpsf_init(ws, *bytes, &cfg, cal, &ctx) != DHPSF_OK) {
        fprintf(stderr, "dhpsf-bench: init failed\n");
        exit(1);
    }
    return ctx;
}

static double run(dhpsf_ctx *ctx, const dhpsf_band *b)
{
    double best = 1e30;
    int i;
    for (i = 0; i < RUNS; i++) {
        double t0 = now();
        if (dhpsf_process_frame(ctx, b, NULL) != DHPSF_OK) { fprintf(stderr, "dhpsf-bench: process failed\n"); exit(1); }
        t0 = now() - t0;
        if (t0 < best) best = t0;
    }
    return best * 1e3;
}

int main(int argc, char **argv)
{
    static float z[2] = { 950.0f, 1050.0f }, th[2] = { 5.0f, 175.0f }, pp[2] = { 6.5f, 7.5f };
    dhpsf_calib cal;
    dhpsf_band b;
    dhpsf_grid g;
    size_t bytes1, bytes3, bytesd;
    uint8_t *img = malloc((size_t)W * H * 3);
    dhpsf_ctx *c1, *c3, *cd;
    double t_depth, t_dr, t_rgb, t_fft = 1e30;
    int i, run_i, inner, border;

    memset(&cal, 0, sizeof cal);
    cal.n = 2; cal.z_mm = z; cal.theta_deg = th; cal.p_px = pp;
    cal.sigma_px = 1.3f; cal.theta_min_deg = 5.0f; cal.theta_max_deg = 175.0f;
    cal.p_min_px = 6.5f; cal.p_max_px = 7.5f;
    for (i = 0; i < W * H * 3; i++) img[i] = (uint8_t)(40.0f + 170.0f * urand());

    cd = make_ctx(1, 1, &cal, &bytesd);
    c1 = make_ctx(1, 0, &cal, &bytes1);
    c3 = make_ctx(3, 0, &cal, &bytes3);
    dhpsf_grid_for(c1, H, &g);
    inner = g.cols * g.rows;
    border = g.restore_cols * g.restore_rows - inner;

    memset(&b, 0, sizeof b);
    b.width = W; b.rows = H; b.planes = 1; b.type = DHPSF_SAMPLE_U8;
    b.plane[0] = img; b.pixel_stride = 1; b.row_stride = W;
    /* --frames N: just process N frames (one plane, depth + restore), for
     * instruction counting under callgrind: the difference of two counts
     * is the cost of one frame without the set-up. */
    if (argc == 3 && strcmp(argv[1], "--frames") == 0) {
        int k, nf = atoi(argv[2]);
        for (k = 0; k < nf; k++)
            if (dhpsf_process_frame(c1, &b, NULL) != DHPSF_OK) return 1;
        printf("tiles %d restore_tiles %d\n", inner, inner + border);
        return 0;
    }
    t_depth = run(cd, &b);
    t_dr = run(c1, &b);
    b.planes = 3; b.pixel_stride = 3; b.row_stride = 3 * W;
    b.plane[0] = img; b.plane[1] = img + 1; b.plane[2] = img + 2;
    t_rgb = run(c3, &b);

    /* The same transforms, nothing else: per inner tile forward + partial
     * cepstrum inverse + restoration inverse; per border tile forward + inverse. */
    {
        dhpsf_scratch *s = &c1->s;
        for (i = 0; i < c1->m * c1->n; i++) s->tile[i] = (dhpsf_s)(urand() * 1e8f);
        dhpsf_fft2_forward(&c1->fft, s->tile, s->rowspec, s->spec);
        for (i = 0; i < c1->nh * c1->m; i++) s->logp[i] = s->spec[i].r;
        for (run_i = 0; run_i < RUNS; run_i++) {
            double t0 = now();
            for (i = 0; i < inner + border; i++) {
                dhpsf_fft2_forward(&c1->fft, s->tile, s->rowspec, s->spec2);
                if (i < inner)
                    dhpsf_fft2_inverse_sym_partial(&c1->fft, s->logp, c1->r, s->colbuf, s->cep_rows, s->rowout, s->cep);
                dhpsf_fft2_inverse(&c1->fft, s->spec, s->rowspec, s->tile);
            }
            t0 = (now() - t0) * 1e3;
            if (t0 < t_fft) t_fft = t0;
        }
    }
    printf("arithmetic %s\n", dhpsf_arithmetic());
    printf("tiles %d count\n", inner);
    printf("restore_tiles %d count\n", inner + border);
    printf("fft_only_ms %.2f ms\n", t_fft);
    printf("depth_ms %.2f ms\n", t_depth);
    printf("depth_ms_per_tile %.3f ms\n", t_depth / inner);
    printf("depth_restore_ms %.2f ms\n", t_dr);
    printf("depth_restore_over_fft %.3f ratio\n", t_dr / t_fft);
    printf("depth_restore_rgb_ms %.2f ms\n", t_rgb);
    printf("workspace_bytes %zu bytes\n", bytes1);
    printf("workspace_depth_only_bytes %zu bytes\n", bytesd);
    printf("workspace_rgb_bytes %zu bytes\n", bytes3);
    free(img);
    return 0;
}
