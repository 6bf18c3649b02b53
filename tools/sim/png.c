/* dhpsf-sim png: a PNG preview of a PGM/PPM/PFM. */
#include "sim.h"

int cmd_png(int argc, char **argv)
{
    const char *range = NULL, *pos[2];
    opt_table t = {.n = 0, .cmd = "png"};
    opt_add(&t, "range", OPT_STR, &range, 0, 0);
    int np = opt_parse(&t, argc, argv, 2, pos, 2);
    if (np != 2)
        die("png: usage: %s png IN.(pgm|pfm) OUT.png [--range LO:HI]", PROG);
    double lo = 0.0, hi = 0.0;
    if (range) {
        char buf[128];
        const char *c = strchr(range, ':');
        size_t n = c ? (size_t)(c - range) : 0;
        if (!c || n == 0 || n >= sizeof buf)
            die("--range: expected LO:HI, got '%s'", range);
        memcpy(buf, range, n);
        buf[n] = 0;
        if (tool_parse_float(buf, -1e30, 1e30, &lo) != 0 || tool_parse_float(c + 1, -1e30, 1e30, &hi) != 0 ||
            !(hi > lo))
            die("--range: expected LO:HI with LO < HI, got '%s'", range);
    }
    char err[512];
    if (ends_with(pos[0], ".pfm")) {
        float *d;
        int w, h, c;
        if (pfm_read(pos[0], &d, &w, &h, &c, err, sizeof err) != 0)
            die("%s", err);
        int rc;
        if (c == 1) { /* a depth map: colour */
            rc = preview_depth_png(pos[1], d, w, h, (float)lo, (float)hi, err, sizeof err);
        } else {
            if (!range) {
                size_t n = (size_t)w * h * c;
                lo = INFINITY;
                hi = -INFINITY;
                for (size_t i = 0; i < n; i++)
                    if (isfinite(d[i])) {
                        lo = d[i] < lo ? d[i] : lo;
                        hi = d[i] > hi ? d[i] : hi;
                    }
                if (!(hi > lo)) {
                    lo = 0.0;
                    hi = 1.0;
                }
            }
            rc = preview_image_png(pos[1], d, w, h, c, (float)lo, (float)hi, err, sizeof err);
        }
        free(d);
        if (rc != 0)
            die("%s", err);
        return 0;
    }
    img_t img;
    read_pnm(pos[0], &img);
    size_t n = (size_t)img.width * img.height * img.channels;
    float *f = xmalloc(sizeof(float) * n);
    for (size_t i = 0; i < n; i++)
        f[i] = img.bytes == 1 ? ((const uint8_t *)img.data)[i] : ((const uint16_t *)img.data)[i];
    if (!range) {
        lo = 0.0;
        hi = img.maxval;
    }
    int rc = preview_image_png(pos[1], f, img.width, img.height, img.channels, (float)lo, (float)hi, err, sizeof err);
    free(f);
    img_free(&img);
    if (rc != 0)
        die("%s", err);
    return 0;
}
