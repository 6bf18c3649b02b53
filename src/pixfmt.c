/* Pixel formats to the core's planes (include/dhpsf/pixfmt.h).
 *
 * One kernel per storage of a sample (byte, 16-bit little-endian, MIPI 10 or
 * 12-bit packed) and output type (f32, u16), generated from one macro so the
 * per-pixel fetch is inlined and no branch on the format sits inside a row
 * loop. Sums of at most four samples below 2^16 are exact in float and in
 * unsigned int, so results do not depend on the order of evaluation or the
 * compiler. */
#include <stdint.h>
#include <string.h>
#include "dhpsf/pixfmt.h"

enum { R = 0, G = 1, B = 2 };

#define INFO(fcc, name, desc, layout, bits, packing, cfa, mp, maxp) \
    {fcc, name, desc, layout, bits, packing, cfa, mp, maxp}
#define BAYER(fcc, name, desc, bits, packing, cfa) \
    INFO(fcc, name, desc, DHPSF_PIXFMT_BAYER, bits, packing, cfa, 1, 3)

static const dhpsf_pixfmt_info formats[] = {
    INFO(DHPSF_PIX_GREY, "GREY", "grey 8-bit", DHPSF_PIXFMT_MONO, 8, 8, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_Y10, "Y10", "grey 10-bit (16-bit LE)", DHPSF_PIXFMT_MONO, 10, 16, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_Y12, "Y12", "grey 12-bit (16-bit LE)", DHPSF_PIXFMT_MONO, 12, 16, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_Y16, "Y16", "grey 16-bit LE", DHPSF_PIXFMT_MONO, 16, 16, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_Y10P, "Y10P", "grey 10-bit MIPI packed", DHPSF_PIXFMT_MONO, 10, 10, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_Y12P, "Y12P", "grey 12-bit MIPI packed", DHPSF_PIXFMT_MONO, 12, 12, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_YUYV, "YUYV", "YUV 4:2:2 YUYV", DHPSF_PIXFMT_YUV422, 8, 8, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_UYVY, "UYVY", "YUV 4:2:2 UYVY", DHPSF_PIXFMT_YUV422, 8, 8, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_NV12, "NV12", "YUV 4:2:0 Y/CbCr", DHPSF_PIXFMT_YUV420SP, 8, 8, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_NV21, "NV21", "YUV 4:2:0 Y/CrCb", DHPSF_PIXFMT_YUV420SP, 8, 8, DHPSF_CFA_NONE, 1, 1),
    INFO(DHPSF_PIX_NV12M, "NM12", "YUV 4:2:0 Y/CbCr, 2 buffers", DHPSF_PIXFMT_YUV420SP, 8, 8, DHPSF_CFA_NONE, 2, 1),
    INFO(DHPSF_PIX_NV21M, "NM21", "YUV 4:2:0 Y/CrCb, 2 buffers", DHPSF_PIXFMT_YUV420SP, 8, 8, DHPSF_CFA_NONE, 2, 1),
    INFO(DHPSF_PIX_RGB24, "RGB3", "RGB 8-8-8", DHPSF_PIXFMT_RGB, 8, 8, DHPSF_CFA_NONE, 1, 3),
    INFO(DHPSF_PIX_BGR24, "BGR3", "BGR 8-8-8", DHPSF_PIXFMT_RGB, 8, 8, DHPSF_CFA_NONE, 1, 3),
    BAYER(DHPSF_PIX_SRGGB8, "RGGB", "Bayer RGGB 8-bit", 8, 8, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG8, "GRBG", "Bayer GRBG 8-bit", 8, 8, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG8, "GBRG", "Bayer GBRG 8-bit", 8, 8, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR8, "BA81", "Bayer BGGR 8-bit", 8, 8, DHPSF_CFA_BGGR),
    BAYER(DHPSF_PIX_SRGGB10, "RG10", "Bayer RGGB 10-bit (16-bit LE)", 10, 16, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG10, "BA10", "Bayer GRBG 10-bit (16-bit LE)", 10, 16, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG10, "GB10", "Bayer GBRG 10-bit (16-bit LE)", 10, 16, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR10, "BG10", "Bayer BGGR 10-bit (16-bit LE)", 10, 16, DHPSF_CFA_BGGR),
    BAYER(DHPSF_PIX_SRGGB12, "RG12", "Bayer RGGB 12-bit (16-bit LE)", 12, 16, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG12, "BA12", "Bayer GRBG 12-bit (16-bit LE)", 12, 16, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG12, "GB12", "Bayer GBRG 12-bit (16-bit LE)", 12, 16, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR12, "BG12", "Bayer BGGR 12-bit (16-bit LE)", 12, 16, DHPSF_CFA_BGGR),
    BAYER(DHPSF_PIX_SRGGB16, "RG16", "Bayer RGGB 16-bit LE", 16, 16, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG16, "GR16", "Bayer GRBG 16-bit LE", 16, 16, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG16, "GB16", "Bayer GBRG 16-bit LE", 16, 16, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR16, "BYR2", "Bayer BGGR 16-bit LE", 16, 16, DHPSF_CFA_BGGR),
    BAYER(DHPSF_PIX_SRGGB10P, "pRAA", "Bayer RGGB 10-bit MIPI packed", 10, 10, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG10P, "pgAA", "Bayer GRBG 10-bit MIPI packed", 10, 10, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG10P, "pGAA", "Bayer GBRG 10-bit MIPI packed", 10, 10, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR10P, "pBAA", "Bayer BGGR 10-bit MIPI packed", 10, 10, DHPSF_CFA_BGGR),
    BAYER(DHPSF_PIX_SRGGB12P, "pRCC", "Bayer RGGB 12-bit MIPI packed", 12, 12, DHPSF_CFA_RGGB),
    BAYER(DHPSF_PIX_SGRBG12P, "pgCC", "Bayer GRBG 12-bit MIPI packed", 12, 12, DHPSF_CFA_GRBG),
    BAYER(DHPSF_PIX_SGBRG12P, "pGCC", "Bayer GBRG 12-bit MIPI packed", 12, 12, DHPSF_CFA_GBRG),
    BAYER(DHPSF_PIX_SBGGR12P, "pBCC", "Bayer BGGR 12-bit MIPI packed", 12, 12, DHPSF_CFA_BGGR),
};

#define N_FORMATS ((int)(sizeof formats / sizeof formats[0]))

/* Colours of (x&1, y&1) per pattern, index (y&1)·2 + (x&1). */
static const unsigned char cfa_colours[5][4] = {
    {G, G, G, G}, {R, G, G, B}, {G, R, B, G}, {G, B, R, G}, {B, G, G, R}};

const dhpsf_pixfmt_info *dhpsf_pixfmt_find(uint32_t fourcc)
{
    int i;
    for (i = 0; i < N_FORMATS; i++)
        if (formats[i].fourcc == fourcc) return &formats[i];
    return NULL;
}

const dhpsf_pixfmt_info *dhpsf_pixfmt_at(int i)
{
    return i >= 0 && i < N_FORMATS ? &formats[i] : NULL;
}

uint32_t dhpsf_pixfmt_fourcc_from_name(const char *name)
{
    uint32_t v = 0;
    int i;
    if (!name || !name[0]) return 0;
    for (i = 0; i < 4; i++) {
        unsigned char c = ' ';
        if (*name) c = (unsigned char)*name++;
        v |= (uint32_t)c << (8 * i);
    }
    return *name ? 0 : v;
}

uint32_t dhpsf_pixfmt_bayer_fourcc(dhpsf_cfa cfa, int bits, int packed)
{
    int i, packing = packed ? bits : (bits == 8 ? 8 : 16);
    if (packed && bits != 10 && bits != 12) return 0;
    for (i = 0; i < N_FORMATS; i++)
        if (formats[i].layout == DHPSF_PIXFMT_BAYER && formats[i].cfa == (int)cfa &&
            formats[i].bits == bits && formats[i].packing == packing)
            return formats[i].fourcc;
    return 0;
}

dhpsf_cfa dhpsf_pixfmt_cfa_from_name(const char *name)
{
    static const char names[4][5] = {"RGGB", "GRBG", "GBRG", "BGGR"};
    int i;
    if (!name) return DHPSF_CFA_NONE;
    for (i = 0; i < 4; i++)
        if (strcmp(name, names[i]) == 0) return (dhpsf_cfa)(DHPSF_CFA_RGGB + i);
    return DHPSF_CFA_NONE;
}

size_t dhpsf_pixfmt_line_bytes(const dhpsf_pixfmt_info *f, int width)
{
    size_t w = (size_t)width;
    if (!f || width < 1) return 0;
    switch (f->layout) {
    case DHPSF_PIXFMT_YUV422: return 2 * w;
    case DHPSF_PIXFMT_RGB: return 3 * w;
    default: break;
    }
    switch (f->packing) {
    case 16: return 2 * w;
    case 10: return (w + 3) / 4 * 5;
    case 12: return (w + 1) / 2 * 3;
    default: return w;
    }
}

/* (rows − 1)·stride + last, or 0 on overflow. */
static size_t span(size_t rows, size_t stride, size_t last)
{
    if (rows > 1 && stride > ((size_t)-1 - last) / (rows - 1)) return 0;
    return (rows - 1) * stride + last;
}

size_t dhpsf_pixfmt_frame_bytes(const dhpsf_pixfmt_info *f, int plane, int width, int height, size_t stride)
{
    size_t line = dhpsf_pixfmt_line_bytes(f, width), h = (size_t)height;
    size_t chroma = 2 * (((size_t)width + 1) / 2); /* one CbCr row */
    if (!line || height < 1 || stride < line || plane < 0 || plane >= f->mem_planes) return 0;
    if (f->layout != DHPSF_PIXFMT_YUV420SP) return span(h, stride, line);
    if (stride < chroma) return 0;
    if (f->mem_planes == 1) return span(h + (h + 1) / 2, stride, chroma);
    return plane == 0 ? span(h, stride, line) : span((h + 1) / 2, stride, chroma);
}

int dhpsf_pixfmt_reflect(int i, int n)
{
    long p, k;
    if (n <= 1) return 0;
    p = 2L * n - 2;
    k = (long)i % p;
    if (k < 0) k += p;
    return (int)(k < n ? k : p - k);
}

/* ------------------------------------------------------------- kernels */

/* Sample x of a row, as an unsigned integer. */
#define GET8(p, x) ((unsigned)(p)[x])
#define GET16(p, x) ((unsigned)(p)[2 * (size_t)(x)] | ((unsigned)(p)[2 * (size_t)(x) + 1] << 8))
#define GET10(p, x)                                                                  \
    (((unsigned)(p)[(size_t)((x) >> 2) * 5 + ((x)&3)] << 2) |                        \
     (((unsigned)(p)[(size_t)((x) >> 2) * 5 + 4] >> (2 * ((x)&3))) & 3u))
#define GET12(p, x)                                                                  \
    (((unsigned)(p)[(size_t)((x) >> 1) * 3 + ((x)&1)] << 4) |                        \
     (((unsigned)(p)[(size_t)((x) >> 1) * 3 + 2] >> (4 * ((x)&1))) & 15u))

/* The two output types: a sample, the mean of 2 and the mean of 4 samples.
 * f32 is exact; u16 rounds halves up, (a + b + 1) / 2, (a + b + c + d + 2) / 4. */
#define F32_ONE(a) ((float)(a))
#define F32_AVG2(a, b) (0.5f * ((float)(a) + (float)(b)))
#define F32_AVG4(a, b, c, d) (0.25f * (((float)(a) + (float)(b)) + ((float)(c) + (float)(d))))
#define U16_ONE(a) ((uint16_t)(a))
#define U16_AVG2(a, b) ((uint16_t)(((a) + (b) + 1u) >> 1))
#define U16_AVG4(a, b, c, d) ((uint16_t)(((a) + (b) + (c) + (d) + 2u) >> 2))

/* One sample per pixel: the value itself (mono, and the Y plane of NV12). */
#define MONO_KERNEL(NAME, GET, T, ONE)                           \
    static void NAME(int w, const unsigned char *r, T *out)      \
    {                                                            \
        int x;                                                   \
        for (x = 0; x < w; x++) out[x] = ONE(GET(r, x));         \
    }

/*
 * Bilinear demosaic of row y from rows a (y−1), r (y), b (y+1). At a green
 * site green is measured, the row's other colour is the mean of the left and
 * right neighbours, the third colour the mean of the upper and lower ones; at
 * a red (blue) site green is the mean of the 4 edge neighbours and blue (red)
 * the mean of the 4 diagonal ones. Columns mirror at the edges.
 */
#define BAYER_KERNEL(NAME, GET, T, ONE, AVG2, AVG4)                                                  \
    static void NAME(int w, int y, int cfa, const unsigned char *a, const unsigned char *r,          \
                     const unsigned char *b, int planes, T *const out[3])                            \
    {                                                                                                \
        const unsigned char *pat = cfa_colours[cfa] + 2 * (y & 1);                                   \
        const int c_even = pat[0], c_odd = pat[1];                                                   \
        const int row_other = c_even == G ? c_odd : c_even; /* R or B: this row's non-green */       \
        int x;                                                                                       \
        for (x = 0; x < w; x++) {                                                                    \
            const int xl = x > 0 ? x - 1 : (w > 1 ? 1 : 0);                                          \
            const int xr = x + 1 < w ? x + 1 : (w > 1 ? w - 2 : 0);                                  \
            const int c = (x & 1) ? c_odd : c_even;                                                  \
            T px[3];                                                                                 \
            if (c == G) {                                                                            \
                px[G] = ONE(GET(r, x));                                                              \
                if (planes == 1) {                                                                   \
                    out[0][x] = px[G];                                                               \
                    continue;                                                                        \
                }                                                                                    \
                px[row_other] = AVG2(GET(r, xl), GET(r, xr));                                        \
                px[2 - row_other] = AVG2(GET(a, x), GET(b, x));                                      \
            } else {                                                                                 \
                px[G] = AVG4(GET(r, xl), GET(r, xr), GET(a, x), GET(b, x));                          \
                if (planes == 1) {                                                                   \
                    out[0][x] = px[G];                                                               \
                    continue;                                                                        \
                }                                                                                    \
                px[c] = ONE(GET(r, x));                                                              \
                px[2 - c] = AVG4(GET(a, xl), GET(a, xr), GET(b, xl), GET(b, xr));                    \
            }                                                                                        \
            out[0][x] = px[R];                                                                       \
            out[1][x] = px[G];                                                                       \
            out[2][x] = px[B];                                                                       \
        }                                                                                            \
    }

/* Everything of one output type: the kernels and the row dispatcher. The
 * two types live in separate functions, so a firmware that only calls the
 * integer converters links no floating point (with --gc-sections). */
#define CONVERTERS(SFX, T, ONE, AVG2, AVG4)                                                          \
    MONO_KERNEL(mono8_##SFX, GET8, T, ONE)                                                           \
    MONO_KERNEL(mono16_##SFX, GET16, T, ONE)                                                         \
    MONO_KERNEL(mono10_##SFX, GET10, T, ONE)                                                         \
    MONO_KERNEL(mono12_##SFX, GET12, T, ONE)                                                         \
    BAYER_KERNEL(bayer8_##SFX, GET8, T, ONE, AVG2, AVG4)                                             \
    BAYER_KERNEL(bayer16_##SFX, GET16, T, ONE, AVG2, AVG4)                                           \
    BAYER_KERNEL(bayer10_##SFX, GET10, T, ONE, AVG2, AVG4)                                           \
    BAYER_KERNEL(bayer12_##SFX, GET12, T, ONE, AVG2, AVG4)                                           \
    /* Arguments already validated. */                                                               \
    static void convert_row_##SFX(const dhpsf_pixfmt_info *f, int w, int y, const unsigned char *a,  \
                                  const unsigned char *r, const unsigned char *b, int planes,         \
                                  T *const out[3])                                                   \
    {                                                                                                \
        int x;                                                                                       \
        switch (f->layout) {                                                                         \
        case DHPSF_PIXFMT_YUV422: {                                                                  \
            const unsigned char *s = r + (f->fourcc == DHPSF_PIX_UYVY ? 1 : 0);                      \
            for (x = 0; x < w; x++) out[0][x] = ONE(s[2 * (size_t)x]);                               \
            return;                                                                                  \
        }                                                                                            \
        case DHPSF_PIXFMT_RGB: {                                                                     \
            const int bgr = f->fourcc == DHPSF_PIX_BGR24;                                            \
            if (planes == 1) {                                                                       \
                for (x = 0; x < w; x++) out[0][x] = ONE(r[3 * (size_t)x + 1]);                       \
                return;                                                                              \
            }                                                                                        \
            for (x = 0; x < w; x++) {                                                                \
                out[bgr ? 2 : 0][x] = ONE(r[3 * (size_t)x]);                                         \
                out[1][x] = ONE(r[3 * (size_t)x + 1]);                                               \
                out[bgr ? 0 : 2][x] = ONE(r[3 * (size_t)x + 2]);                                     \
            }                                                                                        \
            return;                                                                                  \
        }                                                                                            \
        case DHPSF_PIXFMT_BAYER:                                                                     \
            switch (f->packing) {                                                                    \
            case 16: bayer16_##SFX(w, y, f->cfa, a, r, b, planes, out); return;                      \
            case 10: bayer10_##SFX(w, y, f->cfa, a, r, b, planes, out); return;                      \
            case 12: bayer12_##SFX(w, y, f->cfa, a, r, b, planes, out); return;                      \
            default: bayer8_##SFX(w, y, f->cfa, a, r, b, planes, out); return;                       \
            }                                                                                        \
        default:                                                                                     \
            switch (f->packing) {                                                                    \
            case 16: mono16_##SFX(w, r, out[0]); return;                                             \
            case 10: mono10_##SFX(w, r, out[0]); return;                                             \
            case 12: mono12_##SFX(w, r, out[0]); return;                                             \
            default: mono8_##SFX(w, r, out[0]); return;                                              \
            }                                                                                        \
        }                                                                                            \
    }

CONVERTERS(f32, float, F32_ONE, F32_AVG2, F32_AVG4)
CONVERTERS(u16, uint16_t, U16_ONE, U16_AVG2, U16_AVG4)

static dhpsf_err check_planes(const dhpsf_pixfmt_info *f, int planes, void *const out[3])
{
    int c;
    if (planes != 1 && planes != 3) return DHPSF_ERR_FORMAT;
    if (planes > f->max_planes) return DHPSF_ERR_FORMAT;
    for (c = 0; c < planes; c++)
        if (!out[c]) return DHPSF_ERR_ARG;
    return DHPSF_OK;
}

static dhpsf_err check_row_args(const dhpsf_pixfmt_info *f, int width, int y, const void *above, const void *row,
                                const void *below, int planes, void *const out[3])
{
    if (!f || !row || !out || width < 1 || y < 0) return DHPSF_ERR_ARG;
    {
        dhpsf_err e = check_planes(f, planes, out);
        if (e) return e;
    }
    if (f->layout == DHPSF_PIXFMT_BAYER && (!above || !below)) return DHPSF_ERR_ARG;
    return DHPSF_OK;
}

dhpsf_err dhpsf_pixfmt_convert_row(const dhpsf_pixfmt_info *f, int width, int y, const void *above,
                                       const void *row, const void *below, int planes, float *const out[3])
{
    void *o[3] = {NULL, NULL, NULL};
    dhpsf_err e;
    int c;
    for (c = 0; out && c < planes && c < 3; c++) o[c] = out[c];
    e = check_row_args(f, width, y, above, row, below, planes, out ? o : NULL);
    if (e) return e;
    convert_row_f32(f, width, y, (const unsigned char *)above, (const unsigned char *)row,
                    (const unsigned char *)below, planes, out);
    return DHPSF_OK;
}

dhpsf_err dhpsf_pixfmt_convert_row_u16(const dhpsf_pixfmt_info *f, int width, int y, const void *above,
                                       const void *row, const void *below, int planes, uint16_t *const out[3])
{
    void *o[3] = {NULL, NULL, NULL};
    dhpsf_err e;
    int c;
    for (c = 0; out && c < planes && c < 3; c++) o[c] = out[c];
    e = check_row_args(f, width, y, above, row, below, planes, out ? o : NULL);
    if (e) return e;
    convert_row_u16(f, width, y, (const unsigned char *)above, (const unsigned char *)row,
                    (const unsigned char *)below, planes, out);
    return DHPSF_OK;
}

dhpsf_err dhpsf_pixfmt_image_check(const dhpsf_pixfmt_image *img)
{
    const dhpsf_pixfmt_info *f;
    size_t line, need;
    if (!img || !img->data || img->width < 1 || img->height < 1) return DHPSF_ERR_ARG;
    f = dhpsf_pixfmt_find(img->fourcc);
    if (!f) return DHPSF_ERR_FORMAT;
    line = dhpsf_pixfmt_line_bytes(f, img->width);
    if (img->stride < line) return DHPSF_ERR_SIZE;
    need = span((size_t)img->height, img->stride, line);
    if (need == 0 || img->size < need) return DHPSF_ERR_SIZE;
    return DHPSF_OK;
}

static int host_is_le(void)
{
    const uint16_t one = 1;
    unsigned char b;
    memcpy(&b, &one, 1);
    return b == 1;
}

static dhpsf_err check_rows(const dhpsf_pixfmt_image *img, int y0, int rows)
{
    if (y0 < 0 || rows < 1 || y0 > img->height - rows) return DHPSF_ERR_ARG;
    return DHPSF_OK;
}

dhpsf_err dhpsf_pixfmt_band_direct(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                   dhpsf_band *band)
{
    const dhpsf_pixfmt_info *f;
    const unsigned char *base;
    size_t off[3] = {0, 0, 0}, ps = 1;
    dhpsf_sample type = DHPSF_SAMPLE_U8;
    dhpsf_err e = dhpsf_pixfmt_image_check(img);
    int c;
    if (e) return e;
    if (!band) return DHPSF_ERR_ARG;
    e = check_rows(img, y0, rows);
    if (e) return e;
    f = dhpsf_pixfmt_find(img->fourcc);
    if (planes != 1 && planes != 3) return DHPSF_ERR_FORMAT;
    if (planes == 3 && f->layout != DHPSF_PIXFMT_RGB) return DHPSF_ERR_FORMAT;
    switch (f->layout) {
    case DHPSF_PIXFMT_MONO:
        if (f->packing == 16) {
            if (!host_is_le() || ((uintptr_t)img->data & 1u) || (img->stride & 1u))
                return DHPSF_ERR_FORMAT;
            type = DHPSF_SAMPLE_U16;
        } else if (f->packing != 8) {
            return DHPSF_ERR_FORMAT;
        }
        break;
    case DHPSF_PIXFMT_YUV420SP: break;
    case DHPSF_PIXFMT_YUV422:
        ps = 2;
        off[0] = f->fourcc == DHPSF_PIX_UYVY ? 1 : 0;
        break;
    case DHPSF_PIXFMT_RGB: {
        const int bgr = f->fourcc == DHPSF_PIX_BGR24;
        ps = 3;
        if (planes == 1) {
            off[0] = 1;
        } else {
            off[0] = bgr ? 2 : 0;
            off[1] = 1;
            off[2] = bgr ? 0 : 2;
        }
    } break;
    default: return DHPSF_ERR_FORMAT;
    }
    memset(band, 0, sizeof *band);
    base = (const unsigned char *)img->data + (size_t)y0 * img->stride;
    band->width = img->width;
    band->rows = rows;
    band->planes = planes;
    band->type = type;
    for (c = 0; c < planes; c++) band->plane[c] = base + off[c];
    band->pixel_stride = ps;
    band->row_stride = img->stride;
    return DHPSF_OK;
}

/* Validation shared by the two band converters; *f receives the format. */
static dhpsf_err check_band_args(const dhpsf_pixfmt_image *img, int planes, int y0, int rows, void *const out[3],
                                 size_t out_stride, const dhpsf_pixfmt_info **f)
{
    dhpsf_err e = dhpsf_pixfmt_image_check(img);
    if (e) return e;
    *f = dhpsf_pixfmt_find(img->fourcc);
    if (!out) return DHPSF_ERR_ARG;
    e = check_planes(*f, planes, out);
    if (e) return e;
    e = check_rows(img, y0, rows);
    if (e) return e;
    if (out_stride < (size_t)img->width) return DHPSF_ERR_ARG;
    /* every row's offset, in bytes of the wider output type, a valid pointer offset */
    if (rows > 1 && out_stride > (size_t)PTRDIFF_MAX / sizeof(float) / (size_t)rows) return DHPSF_ERR_ARG;
    return DHPSF_OK;
}

static void fill_band(dhpsf_band *band, const dhpsf_pixfmt_image *img, int planes, int rows, dhpsf_sample type,
                      const void *const out[3], size_t row_bytes)
{
    int c;
    memset(band, 0, sizeof *band);
    band->width = img->width;
    band->rows = rows;
    band->planes = planes;
    band->type = type;
    for (c = 0; c < planes; c++) band->plane[c] = out[c];
    band->pixel_stride = 1;
    band->row_stride = row_bytes;
}

/* Rows y-1 and y+1 of the image, mirrored at its edges. */
#define NEIGHBOURS(img, data, y)                                                          \
    data + (size_t)dhpsf_pixfmt_reflect((y)-1, (img)->height) * (img)->stride,          \
        data + (size_t)(y) * (img)->stride,                                               \
        data + (size_t)dhpsf_pixfmt_reflect((y) + 1, (img)->height) * (img)->stride

dhpsf_err dhpsf_pixfmt_convert_band(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                        float *const out[3], size_t out_stride, dhpsf_band *band)
{
    const dhpsf_pixfmt_info *f = NULL;
    const unsigned char *data;
    void *o[3] = {NULL, NULL, NULL};
    dhpsf_err e;
    int i, c;
    for (c = 0; out && c < planes && c < 3; c++) o[c] = out[c];
    e = check_band_args(img, planes, y0, rows, out ? o : NULL, out_stride, &f);
    if (e) return e;
    data = (const unsigned char *)img->data;
    for (i = 0; i < rows; i++) {
        float *dst[3] = {NULL, NULL, NULL};
        for (c = 0; c < planes; c++) dst[c] = out[c] + (size_t)i * out_stride;
        convert_row_f32(f, img->width, y0 + i, NEIGHBOURS(img, data, y0 + i), planes, dst);
    }
    if (band) fill_band(band, img, planes, rows, DHPSF_SAMPLE_F32, (const void *const *)o, out_stride * sizeof(float));
    return DHPSF_OK;
}

dhpsf_err dhpsf_pixfmt_convert_band_u16(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                        uint16_t *const out[3], size_t out_stride, dhpsf_band *band)
{
    const dhpsf_pixfmt_info *f = NULL;
    const unsigned char *data;
    void *o[3] = {NULL, NULL, NULL};
    dhpsf_err e;
    int i, c;
    for (c = 0; out && c < planes && c < 3; c++) o[c] = out[c];
    e = check_band_args(img, planes, y0, rows, out ? o : NULL, out_stride, &f);
    if (e) return e;
    data = (const unsigned char *)img->data;
    for (i = 0; i < rows; i++) {
        uint16_t *dst[3] = {NULL, NULL, NULL};
        for (c = 0; c < planes; c++) dst[c] = out[c] + (size_t)i * out_stride;
        convert_row_u16(f, img->width, y0 + i, NEIGHBOURS(img, data, y0 + i), planes, dst);
    }
    if (band) fill_band(band, img, planes, rows, DHPSF_SAMPLE_U16, (const void *const *)o, out_stride * sizeof(uint16_t));
    return DHPSF_OK;
}
