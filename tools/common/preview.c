/* PNG previews. The depth colour map is our own piecewise-linear rainbow
 * with lightness rising to the middle and falling at both ends, so a depth
 * step reads as a step in colour and brightness alike and the two ends stay
 * distinct from the black used for invalid pixels:
 *   near (zmin) = dark red -> orange -> yellow -> green -> cyan -> blue -> indigo = far (zmax). */
#include "preview.h"
#include "outfile.h"

#include <errno.h>
#include <math.h>
#include <png.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/dhpsf.h"

typedef struct {
    float t;
    float r, g, b;
} anchor;

/* t = 0 is far, t = 1 is near. */
static const anchor depth_map[] = {
    {0.00f, 0.20f, 0.08f, 0.26f}, {0.10f, 0.26f, 0.33f, 0.82f}, {0.22f, 0.16f, 0.62f, 0.96f},
    {0.35f, 0.10f, 0.86f, 0.78f}, {0.50f, 0.42f, 0.97f, 0.38f}, {0.62f, 0.76f, 0.94f, 0.22f},
    {0.72f, 0.97f, 0.76f, 0.20f}, {0.84f, 0.96f, 0.44f, 0.11f}, {0.94f, 0.80f, 0.19f, 0.05f},
    {1.00f, 0.52f, 0.05f, 0.02f},
};

static unsigned char to_byte(float v)
{
    if (!(v > 0.0f))
        return 0;
    if (v >= 1.0f)
        return 255;
    return (unsigned char)lrintf(v * 255.0f);
}

void preview_colour(float t, unsigned char rgb[3])
{
    size_t n = sizeof depth_map / sizeof depth_map[0], i;
    const anchor *a, *b;
    float u;
    if (t <= 0.0f)
        t = 0.0f;
    if (t >= 1.0f)
        t = 1.0f;
    for (i = 1; i + 1 < n && depth_map[i].t < t; i++)
        ;
    a = &depth_map[i - 1];
    b = &depth_map[i];
    u = (t - a->t) / (b->t - a->t);
    rgb[0] = to_byte(a->r + u * (b->r - a->r));
    rgb[1] = to_byte(a->g + u * (b->g - a->g));
    rgb[2] = to_byte(a->b + u * (b->b - a->b));
}

/* Pixels come from a callback so one PNG writer serves both previews and
 * only one row is ever held in memory. */
typedef void (*row_fn)(const void *ctx, int y, unsigned char *row);

/* libpng's own handlers print to stderr; the tools say one line themselves. */
static void png_quiet_error(png_structp png, png_const_charp msg)
{
    (void)msg;
    png_longjmp(png, 1);
}

static void png_quiet_warning(png_structp png, png_const_charp msg)
{
    (void)png;
    (void)msg;
}

static int write_png(const char *path, int width, int height, int channels, int bits, row_fn fill,
                     const void *ctx, char *err, size_t errlen)
{
    outfile o;
    png_structp png;
    png_infop info;
    unsigned char *volatile row = NULL;
    int y;

    if (outfile_open(&o, path, 0, err, errlen) != 0)
        return -1;
    png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, png_quiet_error, png_quiet_warning);
    info = png ? png_create_info_struct(png) : NULL;
    if (info == NULL) {
        png_destroy_write_struct(&png, NULL);
        outfile_abort(&o);
        snprintf(err, errlen, "%s: out of memory", path);
        return -1;
    }
    /* libpng reports errors by longjmp-ing back here. */
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        free(row);
        if (o.err != 0) /* the file's own error, said by the commit */
            return outfile_commit(&o, err, errlen);
        outfile_abort(&o);
        snprintf(err, errlen, "%s: PNG write error", path);
        return -1;
    }
    row = malloc((size_t)width * (size_t)channels * (size_t)(bits / 8));
    if (row == NULL)
        png_error(png, "out of memory");
    png_init_io(png, o.f);
    png_set_IHDR(png, info, (png_uint_32)width, (png_uint_32)height, bits,
                 channels == 3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (y = 0; y < height; y++) {
        fill(ctx, y, row);
        png_write_row(png, row);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(row);
    return outfile_commit(&o, err, errlen);
}

typedef struct {
    const float *data;
    int width, channels;
    float lo, hi;
} rows_src;

static void depth_row(const void *ctx, int y, unsigned char *row)
{
    const rows_src *s = ctx;
    const float *d = s->data + (size_t)y * (size_t)s->width;
    int x;
    for (x = 0; x < s->width; x++) {
        if (isfinite(d[x]))
            preview_colour((s->hi - d[x]) / (s->hi - s->lo), row + 3 * x);
        else
            row[3 * x] = row[3 * x + 1] = row[3 * x + 2] = 0;
    }
}

static void image_row(const void *ctx, int y, unsigned char *row)
{
    const rows_src *s = ctx;
    size_t n = (size_t)s->width * (size_t)s->channels, i;
    const float *d = s->data + (size_t)y * n;
    for (i = 0; i < n; i++)
        row[i] = to_byte((d[i] - s->lo) / (s->hi - s->lo));
}

static int bad_args(const char *path, const float *data, int width, int height, char *err,
                    size_t errlen)
{
    if (data == NULL || width <= 0 || height <= 0 || width > 0x7fffff) {
        snprintf(err, errlen, "%s: invalid image for PNG", path);
        return 1;
    }
    return 0;
}

int preview_depth_png(const char *path, const float *depth, int width, int height, float zmin,
                      float zmax, char *err, size_t errlen)
{
    rows_src s;
    if (bad_args(path, depth, width, height, err, errlen))
        return -1;
    if (!(zmin < zmax)) {
        size_t n = (size_t)width * (size_t)height, i;
        zmin = INFINITY;
        zmax = -INFINITY;
        for (i = 0; i < n; i++) {
            if (isfinite(depth[i])) {
                zmin = fminf(zmin, depth[i]);
                zmax = fmaxf(zmax, depth[i]);
            }
        }
        if (!(zmin < zmax)) {
            /* No or one distinct depth: centre it in the map. */
            float c = isfinite(zmin) ? zmin : 0.0f;
            zmin = c - 1.0f;
            zmax = c + 1.0f;
        }
    }
    s.data = depth;
    s.width = width;
    s.channels = 1;
    s.lo = zmin;
    s.hi = zmax;
    return write_png(path, width, height, 3, 8, depth_row, &s, err, errlen);
}

int preview_image_png(const char *path, const float *data, int width, int height, int channels,
                      float lo, float hi, char *err, size_t errlen)
{
    rows_src s;
    if (bad_args(path, data, width, height, err, errlen))
        return -1;
    if ((channels != 1 && channels != 3) || !(hi > lo)) {
        snprintf(err, errlen, "%s: invalid image for PNG", path);
        return -1;
    }
    s.data = data;
    s.width = width;
    s.channels = channels;
    s.lo = lo;
    s.hi = hi;
    return write_png(path, width, height, channels, 8, image_row, &s, err, errlen);
}

typedef struct {
    const float *depth;
    int width;
} mm_rows;

/* PNG stores 16-bit samples big-endian */
static void mm_row(const void *ctx, int y, unsigned char *row)
{
    const mm_rows *m = ctx;
    int x;
    for (x = 0; x < m->width; x++) {
        uint16_t v;
        dhpsf_depth_to_u16(m->depth + (size_t)y * (size_t)m->width + (size_t)x, 1, 1.0f, &v);
        row[2 * x] = (unsigned char)(v >> 8);
        row[2 * x + 1] = (unsigned char)(v & 255u);
    }
}

int depth_png16_write(const char *path, const float *depth, int width, int height, char *err, size_t errlen)
{
    mm_rows m;
    m.depth = depth;
    m.width = width;
    return write_png(path, width, height, 1, 16, mm_row, &m, err, errlen);
}
