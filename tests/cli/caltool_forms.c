/* The calibration's forms side by side, for tests/cli/test_caltool.sh: the text
 * file (dhpsf_calib_parse), the blob file (dhpsf_calib_blob_view and _load),
 * and two generated C headers compiled into this program — calform.h
 * (const arrays + const dhpsf_calib) and calblobh.h (const uint8_t blob +
 * loader). Every form must give the same dhpsf_calib bit for bit, the same
 * θ→z and z→θ,p lookups and the same processed frame.
 *
 *   caltool_forms CAL.txt CAL.bin      exit 0 = identical, 1 = differs
 *
 * Built by the test with -std=c99 -Wall -Wextra -Wpedantic -Werror, which
 * is also the check that the generated headers compile cleanly. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/calib_blob.h"
#include "dhpsf/dhpsf.h"
#include "calform.h"
#include "calblobh.h"

#define NFORMS 5
#define W 256
#define H 192

static const char *names[NFORMS] = {"text", "header", "blob view", "blob load", "blob header"};
static int bad;

static void differs(const char *what, int k)
{
    fprintf(stderr, "caltool_forms: %s differs between %s and %s\n", what, names[0], names[k]);
    bad = 1;
}

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) {
        fputs("caltool_forms: out of memory\n", stderr);
        exit(2);
    }
    return p;
}

static unsigned char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    unsigned char *b = NULL;
    long n;
    if (!f || fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "caltool_forms: cannot read %s\n", path);
        exit(2);
    }
    b = (unsigned char *)xmalloc((size_t)n + 1);
    if (fread(b, 1, (size_t)n, f) != (size_t)n) {
        fprintf(stderr, "caltool_forms: cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    *len = (size_t)n;
    return b;
}

static int same_arr(const float *a, const float *b, int n)
{
    return (a == NULL) == (b == NULL) && (a == NULL || memcmp(a, b, (size_t)n * sizeof *a) == 0);
}

#define SAME_F(f) (memcmp(&a->f, &b->f, sizeof a->f) == 0)

static void compare_calib(const dhpsf_calib *a, const dhpsf_calib *b, int k)
{
    int c;
    if (a->n != b->n || a->channels != b->channels || a->tile != b->tile || a->q != b->q) {
        differs("a count", k);
        return;
    }
    if (!SAME_F(sigma_px) || !SAME_F(theta_min_deg) || !SAME_F(theta_max_deg) || !SAME_F(p_min_px) ||
        !SAME_F(p_max_px) || !SAME_F(annulus_lo_px) || !SAME_F(annulus_hi_px) || !SAME_F(smooth_px) ||
        !SAME_F(wiener_snr) || !SAME_F(conf_min))
        differs("a scalar field", k);
    if (!same_arr(a->z_mm, b->z_mm, a->n) || !same_arr(a->theta_deg, b->theta_deg, a->n) ||
        !same_arr(a->p_px, b->p_px, a->n))
        differs("the depth table", k);
    for (c = 0; c < 3; c++)
        if (!same_arr(a->theta_ch[c], b->theta_ch[c], a->n) || !same_arr(a->p_ch[c], b->p_ch[c], a->n))
            differs("a colour table", k);
}

static void compare_lookups(const dhpsf_calib *const *f)
{
    int i, k, c;
    for (i = -500; i <= 2300; i++) {
        float th = (float)i * 0.0771f, z0, p0, z, p;
        z0 = dhpsf_calib_z(f[0], th, &p0);
        for (k = 1; k < NFORMS; k++) {
            z = dhpsf_calib_z(f[k], th, &p);
            if (memcmp(&z, &z0, sizeof z) || memcmp(&p, &p0, sizeof p)) differs("dhpsf_calib_z", k);
        }
    }
    for (i = 0; i <= 400; i++) {
        float zq = f[0]->z_mm[0] - 5.0f + (f[0]->z_mm[f[0]->n - 1] - f[0]->z_mm[0] + 10.0f) * (float)i / 400.0f;
        for (c = 0; c < 3; c++) {
            float t0 = 0, p0 = 0;
            int e0 = dhpsf_calib_at_z(f[0], c, zq, &t0, &p0);
            for (k = 1; k < NFORMS; k++) {
                float t = 0, p = 0;
                int e = dhpsf_calib_at_z(f[k], c, zq, &t, &p);
                if (e != e0 || memcmp(&t, &t0, sizeof t) || memcmp(&p, &p0, sizeof p)) differs("dhpsf_calib_at_z", k);
            }
        }
    }
}

typedef struct {
    float *depth, *restored[3];
    dhpsf_tile *tiles;
} outputs;

static size_t ntiles;

/* A noise texture coded with each plane's lobe pair at the table's middle
 * distance (two shifted copies), processed with calibration cal. */
static void process(const dhpsf_calib *cal, const uint16_t *const *planes, int np, outputs *o)
{
    dhpsf_config cfg;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_band band;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    size_t size;
    void *ws;
    int c, e;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = W;
    cfg.planes = np;
    cfg.tile_w = cfg.tile_h = 128;   /* the frame is smaller than the default 256 */
    size = dhpsf_workspace_size(&cfg, cal);
    if (size == 0) {
        fputs("caltool_forms: no workspace size for this calibration\n", stderr);
        exit(2);
    }
    ws = xmalloc(size + DHPSF_WORKSPACE_ALIGN);
    e = dhpsf_init((char *)ws + (DHPSF_WORKSPACE_ALIGN - (size_t)ws % DHPSF_WORKSPACE_ALIGN) % DHPSF_WORKSPACE_ALIGN,
                   size, &cfg, cal, &ctx);
    if (e == DHPSF_OK) e = dhpsf_grid_for(ctx, H, &g);
    if (e != DHPSF_OK) {
        fprintf(stderr, "caltool_forms: init: %s\n", dhpsf_strerror(e));
        exit(2);
    }
    memset(&fb, 0, sizeof fb);
    fb.width = W;
    fb.height = H;
    o->depth = (float *)xmalloc(sizeof(float) * W * H);
    fb.depth_mm = o->depth;
    fb.depth_stride = W;
    for (c = 0; c < np; c++) fb.restored[c] = o->restored[c] = (float *)xmalloc(sizeof(float) * W * H);
    fb.restored_stride = W;
    ntiles = (size_t)g.cols * (size_t)g.rows;
    o->tiles = (dhpsf_tile *)xmalloc(sizeof(dhpsf_tile) * ntiles);
    memset(o->tiles, 0, sizeof(dhpsf_tile) * (size_t)g.cols * (size_t)g.rows);
    fb.tiles = o->tiles;
    fb.tiles_cols = g.cols;
    fb.tiles_rows = g.rows;
    dhpsf_framebuf_sink(&fb, &sink);
    memset(&band, 0, sizeof band);
    band.width = W;
    band.rows = H;
    band.planes = np;
    band.type = DHPSF_SAMPLE_U16;   /* the float and the fixed build both take it */
    for (c = 0; c < np; c++) band.plane[c] = planes[c];
    band.pixel_stride = 1;
    band.row_stride = W * sizeof(uint16_t);
    e = dhpsf_process_frame(ctx, &band, &sink);
    if (e != DHPSF_OK || fb.overflow) {
        fprintf(stderr, "caltool_forms: process: %s\n", dhpsf_strerror(e));
        exit(2);
    }
    free(ws);
}

int main(int argc, char **argv)
{
    dhpsf_calib_buf *tbuf, *lbuf, *hbuf;
    const dhpsf_calib *f[NFORMS];
    dhpsf_calib view;
    unsigned char *text, *blob;
    size_t tlen, blen;
    float *src;
    uint16_t *planes[3];
    outputs out[NFORMS];
    int e, line = 0, k, c, i, np, valid = 0;
    unsigned s = 12345u;
    if (argc != 3) {
        fputs("usage: caltool_forms CAL.txt CAL.bin\n", stderr);
        return 2;
    }
    tbuf = (dhpsf_calib_buf *)xmalloc(sizeof *tbuf);
    lbuf = (dhpsf_calib_buf *)xmalloc(sizeof *lbuf);
    hbuf = (dhpsf_calib_buf *)xmalloc(sizeof *hbuf);
    text = read_all(argv[1], &tlen);
    blob = read_all(argv[2], &blen);   /* malloc'd: aligned for the view */
    if ((e = dhpsf_calib_parse((const char *)text, tlen, tbuf, &line)) != DHPSF_OK ||
        (e = dhpsf_calib_blob_view(blob, blen, &view)) != DHPSF_OK ||
        (e = dhpsf_calib_blob_load(blob, blen, lbuf)) != DHPSF_OK || (e = calblobh_load(hbuf)) != DHPSF_OK ||
        (e = dhpsf_calib_validate(&calform)) != DHPSF_OK) {
        fprintf(stderr, "caltool_forms: a form does not load: %s (line %d)\n", dhpsf_strerror(e), line);
        return 1;
    }
    f[0] = &tbuf->cal;
    f[1] = &calform;
    f[2] = &view;
    f[3] = &lbuf->cal;
    f[4] = &hbuf->cal;
    for (k = 1; k < NFORMS; k++) compare_calib(f[0], f[k], k);
    if (bad) return 1;
    compare_lookups(f);

    np = calform.channels == 3 ? 3 : 1;
    src = (float *)xmalloc(sizeof(float) * W * H);
    for (i = 0; i < W * H; i++) {
        s = s * 1664525u + 1013904223u;
        src[i] = (float)(s >> 24);
    }
    for (c = 0; c < np; c++) {
        float th, p;
        int dx, dy, x, y;
        dhpsf_calib_at_z(&calform, c, 0.5f * (calform.z_mm[0] + calform.z_mm[calform.n - 1]), &th, &p);
        dx = (int)(p * cosf(th * 0.0174532925f) + (p >= 0 ? 0.5f : -0.5f));
        dy = (int)(p * sinf(th * 0.0174532925f) + 0.5f);
        planes[c] = (uint16_t *)xmalloc(sizeof(uint16_t) * W * H);
        for (y = 0; y < H; y++)
            for (x = 0; x < W; x++) {
                int x1 = (x + dx + W) % W, y1 = (y + dy + H) % H, x2 = (x - dx + W) % W, y2 = (y - dy + H) % H;
                planes[c][y * W + x] = (uint16_t)(src[y1 * W + x1] + src[y2 * W + x2]);
            }
    }
    for (k = 0; k < NFORMS; k++) process(f[k], (const uint16_t *const *)planes, np, &out[k]);
    for (k = 1; k < NFORMS; k++) {
        if (memcmp(out[k].depth, out[0].depth, sizeof(float) * W * H)) differs("the depth map", k);
        if (memcmp(out[k].tiles, out[0].tiles, sizeof(dhpsf_tile) * ntiles)) differs("the tile grid", k);
        for (c = 0; c < np; c++)
            if (memcmp(out[k].restored[c], out[0].restored[c], sizeof(float) * W * H)) differs("a restored plane", k);
    }
    for (i = 0; i < W * H; i++) valid += out[0].depth[i] == out[0].depth[i];
    if (bad) return 1;
    printf("caltool_forms: %d forms identical: fields, %d theta->z and %d z->theta,p lookups, a %dx%d frame of %d "
           "plane%s (depth valid at %d%% of pixels)\n",
           NFORMS, 2801, 401 * 3, W, H, np, np > 1 ? "s" : "", 100 * valid / (W * H));
    for (k = 0; k < NFORMS; k++) {
        free(out[k].depth);
        free(out[k].tiles);
        for (c = 0; c < np; c++) free(out[k].restored[c]);
    }
    for (c = 0; c < np; c++) free(planes[c]);
    free(src);
    free(text);
    free(blob);
    free(tbuf);
    free(lbuf);
    free(hbuf);
    return 0;
}
