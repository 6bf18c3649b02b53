/* PLY point clouds (ply.h). */
#include "ply.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "outfile.h"

/* float32 little-endian whatever the host */
static void put_f32(unsigned char *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, 4);
    p[0] = (unsigned char)u;
    p[1] = (unsigned char)(u >> 8);
    p[2] = (unsigned char)(u >> 16);
    p[3] = (unsigned char)(u >> 24);
}

int ply_write(const char *path, const float *depth, const float *intensity, const float *conf,
              const float *sigma, int width, int height, const tool_camera *cam, long *points, char *err, size_t errlen)
{
    outfile o;
    long n = 0;
    size_t i, npix = (size_t)width * (size_t)height;
    double cx, cy, k = cam->pixel_um * 1e-3 / cam->focal_mm; /* mm of x per mm of z per pixel */
    int x, y;
    if (points) *points = 0;
    for (i = 0; i < npix; i++) n += depth[i] > 0.0f && isfinite(depth[i]);
    camera_principal(cam, width, height, &cx, &cy);
    if (outfile_open(&o, path, 0, err, errlen) != 0) return -1;
    fprintf(o.f,
            "ply\nformat binary_little_endian 1.0\n"
            "comment dhpsf point cloud: mm, x right, y down, z along the optical axis\n"
            "comment frame %dx%d focal_mm %.9g pixel_um %.9g principal_px %.9g %.9g\n"
            "element vertex %ld\n"
            "property float x\nproperty float y\nproperty float z\n"
            "property float intensity\nproperty float confidence\nproperty float sigma\nend_header\n",
            width, height, cam->focal_mm, cam->pixel_um, cx, cy, n);
    for (y = 0; y < height; y++)
        for (x = 0; x < width; x++) {
            size_t j = (size_t)y * (size_t)width + (size_t)x;
            unsigned char rec[24];
            double z = depth[j];
            if (!(z > 0.0) || !isfinite(z)) continue;
            put_f32(rec, (float)((x - cx) * k * z));
            put_f32(rec + 4, (float)((y - cy) * k * z));
            put_f32(rec + 8, (float)z);
            put_f32(rec + 12, intensity ? intensity[j] : NAN);
            put_f32(rec + 16, conf ? conf[j] : NAN);
            put_f32(rec + 20, sigma ? sigma[j] : NAN);
            fwrite(rec, 1, sizeof rec, o.f);
        }
    if (outfile_commit(&o, err, errlen) != 0) return -1;
    if (points) *points = n;
    return 0;
}
