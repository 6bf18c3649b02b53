/* The JSON sidecar of a depth stream (docs/outputs.md, "Sidecar"): what a
 * reader needs to turn the 16-bit samples back into millimetres and points —
 * size, depth scale and units, the invalid value, byte order, the camera's
 * intrinsics, the calibration's identity, the clock of the per-frame
 * timestamps. Written atomically (outfile.h), rewritten at the end of a
 * stream with the frame count. */
#ifndef DHPSF_TOOLS_SIDECAR_H
#define DHPSF_TOOLS_SIDECAR_H
#include <stddef.h>
#include <stdint.h>

#include "camera.h"
#include "dhpsf/dhpsf.h"

typedef struct {
    const char *tool;          /* the writing program */
    const char *format;        /* "z16" (raw frames back to back) or "png16" (a PNG per frame) */
    const char *data;          /* the file or directory the sidecar describes */
    const char *frames_file;   /* per-frame timestamps (CSV), NULL if none */
    int width, height;
    double depth_scale_mm;     /* millimetres per code */
    const char *device;        /* capture device or camera id, NULL if none */
    const char *pixel_format;  /* fourcc as text, NULL if none */
    const char *clock;         /* of the timestamps: "CLOCK_MONOTONIC" or "unknown" */
    const tool_camera *camera; /* NULL: intrinsics unknown (null in the JSON) */
    const char *calib_path;
    const dhpsf_calib *cal;
    const dhpsf_config *cfg;   /* the resolved processing configuration */
    long frames;               /* frames written so far; -1 while the stream runs */
} sidecar_info;

int sidecar_write(const char *path, const sidecar_info *s, char *err, size_t errlen);

/* The calibration's identity: the CRC-32 of its blob (calib_blob.h), the
 * same for the text and the blob forms of one table. 0, or -1 when the
 * calibration has no blob form. */
int calib_identity(const dhpsf_calib *cal, uint32_t *crc);
#endif
