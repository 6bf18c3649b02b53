/* Point clouds as PLY (binary little-endian 1.0), read by MeshLab,
 * CloudCompare, Open3D, PCL, meshio. One vertex per pixel with a valid depth:
 *   float x, y, z     mm, camera frame: x right, y down, z along the optical
 *                     axis (= the depth map's distance), pinhole model
 *                     x = (u − cx)·pitch·z / f, y = (v − cy)·pitch·z / f
 *   float intensity   the restored image at that pixel (input units; the
 *                     depth plane, green, for colour)
 *   float confidence  the depth's confidence
 *   float sigma       the depth's 1-σ error bar, mm (DHPSF_ROW_SIGMA)
 * The header's comments give the intrinsics and the frame size. */
#ifndef DHPSF_TOOLS_PLY_H
#define DHPSF_TOOLS_PLY_H
#include <stddef.h>

#include "camera.h"

/* depth (mm, NaN invalid), intensity, conf and sigma (mm): width × height, stride
 * width; intensity, conf or sigma may be NULL (written as NaN). Written atomically
 * (outfile.h). 0, or -1 with "PATH: what" in err. *points (may be NULL) gets
 * the vertex count. */
int ply_write(const char *path, const float *depth, const float *intensity, const float *conf,
              const float *sigma, int width, int height, const tool_camera *cam, long *points, char *err, size_t errlen);
#endif
