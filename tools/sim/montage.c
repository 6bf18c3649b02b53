/* dhpsf-sim montage: PSFs over depth and wavelength in one picture. */
#include "sim.h"

/* The README's picture: coded | depth (colour, NaN black) | restored, side
 * by side with a white gap. */
int cmd_montage(int argc, char **argv)
{
    const char *pos[4];
    double zlo = 950.0, zhi = 1050.0;
    opt_table t = {.n = 0, .cmd = "montage"};
    opt_add(&t, "zmin", OPT_DBL, &zlo, -1e30, 1e30);
    opt_add(&t, "zmax", OPT_DBL, &zhi, -1e30, 1e30);
    int np = opt_parse(&t, argc, argv, 2, pos, 4);
    if (np != 4)
        die("montage: usage: %s montage OUT.png CODED.pgm DEPTH.pfm RESTORED.pgm [--zmin Z --zmax Z]", PROG);
    char err[512];
    img_t a, c;
    float *d;
    int w, h, ch;
    if (img_read_pnm(pos[1], &a, err, sizeof err) != 0 || pfm_read(pos[2], &d, &w, &h, &ch, err, sizeof err) != 0 ||
        img_read_pnm(pos[3], &c, err, sizeof err) != 0)
        die("%s", err);
    if (a.width != w || c.width != w || a.height != h || c.height != h || ch != 1)
        die("montage: the three images differ in size");
    const int gap = 8, W = 3 * w + 2 * gap;
    float *out = malloc(sizeof *out * (size_t)W * h * 3);
    if (!out)
        die("out of memory");
    for (int y = 0; y < h; y++)
        for (int x = 0; x < W; x++) {
            float *o = out + ((size_t)y * W + x) * 3;
            int panel = x / (w + gap), px = x % (w + gap);
            if (px >= w) { o[0] = o[1] = o[2] = 255.0f; continue; }
            size_t i = (size_t)y * w + px;
            const img_t *g = panel == 0 ? &a : &c;
            if (panel == 1) {
                unsigned char rgb[3] = {0, 0, 0};
                if (isfinite(d[i])) preview_colour((float)((d[i] - zlo) / (zhi - zlo)), rgb);
                o[0] = rgb[0]; o[1] = rgb[1]; o[2] = rgb[2];
            } else {
                float v = g->bytes == 1 ? ((const unsigned char *)g->data)[i * g->channels]
                                        : ((const uint16_t *)g->data)[i * g->channels];
                v = v * 255.0f / (float)g->maxval;
                o[0] = o[1] = o[2] = v;
            }
        }
    if (preview_image_png(pos[0], out, W, h, 3, 0.0f, 255.0f, err, sizeof err) != 0)
        die("%s", err);
    free(out); free(d); img_free(&a); img_free(&c);
    return 0;
}
