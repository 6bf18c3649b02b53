/* Image files for the tools (not the core): PGM/PPM (P5/P6, 8 or 16 bit) and
 * PFM (float32, 1 or 3 channels). Every reader validates strictly and reports
 * one clear line in err; nothing here exits. */
#ifndef DHPSF_TOOLS_IMGIO_H
#define DHPSF_TOOLS_IMGIO_H
#include <stddef.h>
#include <stdint.h>

#define IMG_MAX_DIM 65536          /* per side */
#define IMG_MAX_PIXELS (1u << 28)  /* 268 M pixels: larger headers are refused */

typedef struct {
    int width, height;
    int channels;    /* 1 (PGM) or 3 (PPM, interleaved RGB) */
    int maxval;      /* 1 .. 65535 as in the file */
    int bytes;       /* 1 when maxval < 256, else 2 */
    void *data;      /* width*height*channels samples, row-major, 16-bit in host order; malloc'd */
} img_t;

/* 0 on success; -1 with a message "PATH: what is wrong" in err. */
int img_read_pnm(const char *path, img_t *img, char *err, size_t errlen);
int img_write_pnm(const char *path, const img_t *img, char *err, size_t errlen);
/* Allocates a zeroed image; 0 or -1 (err filled). */
int img_alloc(img_t *img, int width, int height, int channels, int maxval, char *err, size_t errlen);
void img_free(img_t *img);

/* Write float samples (channels 1 or 3, interleaved, top row first in memory)
 * quantised to [0, maxval] after mapping [lo, hi] -> [0, maxval], clamped. */
int img_write_pnm_float(const char *path, const float *data, int width, int height, int channels,
                        float lo, float hi, int maxval, char *err, size_t errlen);

/* PFM: data is top row first in memory (the file stores bottom row first;
 * the functions flip). Little-endian files are written; both endiannesses read.
 * pfm_read mallocs *data. */
int pfm_write(const char *path, const float *data, int width, int height, int channels,
              char *err, size_t errlen);
int pfm_read(const char *path, float **data, int *width, int *height, int *channels,
             char *err, size_t errlen);
#endif
