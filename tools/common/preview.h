/* Human-viewable previews: colour-mapped depth maps as PNG (libpng). */
#ifndef DHPSF_TOOLS_PREVIEW_H
#define DHPSF_TOOLS_PREVIEW_H
#include <stddef.h>

/* Colour-maps depth (mm) over [zmin, zmax] (turbo-like map, near = red..far = blue
 * or as documented in the file), NaN -> black, into an 8-bit RGB PNG.
 * If zmin >= zmax the finite range of the data is used. 0 or -1 (err filled). */
int preview_depth_png(const char *path, const float *depth, int width, int height,
                      float zmin, float zmax, char *err, size_t errlen);

/* The depth colour map at t in [0, 1] (0 = near, clamped), as 8-bit RGB. */
void preview_colour(float t, unsigned char rgb[3]);

/* 8-bit PNG from float samples mapped [lo, hi] -> [0, 255] (channels 1 or 3, interleaved). */
int preview_image_png(const char *path, const float *data, int width, int height, int channels,
                      float lo, float hi, char *err, size_t errlen);
/* Depth (mm, NaN invalid) as a 16-bit grey PNG in millimetres, 0 = invalid,
 * 65535 saturating (dhpsf_depth_to_u16 with 1 code per mm): the ROS 16UC1
 * convention most depth viewers read. Not a preview, but the same writer. */
int depth_png16_write(const char *path, const float *depth, int width, int height, char *err, size_t errlen);
#endif
