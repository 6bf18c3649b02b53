/* The scene's depth maps: steps, a slanted plane, a sphere, a file. */
#include "sim.h"

void depth_map(float *z, int w, int h, const char *shape, double znear, double zfar, long bands)
{
    if (ends_with(shape, ".pfm")) {
        float *d;
        int dw, dh;
        read_pfm1(shape, &d, &dw, &dh);
        if (dw != w || dh != h)
            die("%s is %dx%d but the scene is %dx%d", shape, dw, dh, w, h);
        for (size_t i = 0; i < (size_t)w * h; i++) {
            if (!isfinite(d[i]) || d[i] <= 0.0f)
                die("%s: depth %g at pixel %zu is not a distance in mm", shape, d[i], i);
            z[i] = (float)(floor(d[i] * 2.0 + 0.5) / 2.0);
        }
        free(d);
        return;
    }
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double v;
            if (strcmp(shape, "steps") == 0) {
                long k = (long)x * bands / w;
                v = bands > 1 ? znear + (zfar - znear) * k / (bands - 1) : znear;
            } else if (strcmp(shape, "slant") == 0) {
                v = znear + (zfar - znear) * (x + 0.5) / w;
            } else { /* sphere: a spherical cap (sphere radius 1.25× the cap's) in front of a plane at zfar */
                double R = 0.35 * (w < h ? w : h), Rs = 1.25 * R;
                double dx = x - (w - 1) / 2.0, dy = y - (h - 1) / 2.0, rr = dx * dx + dy * dy;
                double base = sqrt(Rs * Rs - R * R), top = Rs - base;
                v = zfar;
                if (rr < R * R)
                    v = zfar - (zfar - znear) * (sqrt(Rs * Rs - rr) - base) / top;
            }
            z[(size_t)y * w + x] = (float)(floor(v * 2.0 + 0.5) / 2.0); /* 0.5 mm: the kernel cache's step */
        }
}
