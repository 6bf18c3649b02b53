/* Camera intrinsics for the tools' point clouds and sidecars: a small text
 * file beside the calibration (docs/outputs.md, "Camera file").
 *
 *   dhpsf-camera 1
 *   focal_mm 90.9          pinhole focal length (image distance), mm
 *   pixel_um 1.4           pixel pitch, µm (square pixels)
 *   principal_px 959.5 539.5   optional; default the frame's centre
 *
 * Why not in the calibration: the calibration describes the PSF (θ, p over
 * z) and is what the core and firmware load (text and a fixed binary blob);
 * the intrinsics describe lens and sensor geometry, which only the host tools
 * need, and change with a crop or binning while the PSF table does not. */
#ifndef DHPSF_TOOLS_CAMERA_H
#define DHPSF_TOOLS_CAMERA_H
#include <stddef.h>

typedef struct {
    double focal_mm;      /* (0, 1e5] */
    double pixel_um;      /* (0, 1e4] */
    double cx, cy;        /* principal point, px (x right, y down from the top-left pixel's centre) */
    int has_principal;    /* 0: cx, cy follow the frame (camera_principal) */
} tool_camera;

/* 0, or -1 with "PATH[:LINE]: what" in err. */
int camera_load(const char *path, tool_camera *cam, char *err, size_t errlen);

/* The principal point for a width × height frame: the file's, or the centre
 * ((w − 1)/2, (h − 1)/2). */
void camera_principal(const tool_camera *cam, int width, int height, double *cx, double *cy);
#endif
