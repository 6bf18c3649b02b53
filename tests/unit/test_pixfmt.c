/* Pixel-format converters (include/dhpsf/pixfmt.h): the format table, row
 * and frame sizes, every unpacking against an independent packer, the
 * bilinear demosaic against a brute-force reference (every pattern, every
 * packing, odd sizes, borders; float exact, uint16 rounded half up),
 * exactness on constant and linear colour fields, band-by-band = whole
 * frame, zero-copy band descriptions, and no write past an output row. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "dhpsf/pixfmt.h"
#include "testutil.h"

#define GUARD 8
#define CANARY -12345.0f

static uint32_t rng_state = 1;
static unsigned rnd(unsigned bits)
{
    rng_state = rng_state * 1664525u + 1013904223u;
    return (rng_state >> 8) & ((1u << bits) - 1u);
}

/* Stores sample v at pixel x of a row in the given packing (the test's own
 * packer, written from the V4L2 documentation). */
static void pack(unsigned char *row, int x, unsigned v, int packing)
{
    switch (packing) {
    case 16:
        row[2 * x] = (unsigned char)(v & 0xffu);
        row[2 * x + 1] = (unsigned char)(v >> 8);
        break;
    case 10: {
        unsigned char *g = row + (x / 4) * 5;
        g[x % 4] = (unsigned char)(v >> 2);
        g[4] = (unsigned char)((g[4] & ~(3u << (2 * (x % 4)))) | ((v & 3u) << (2 * (x % 4))));
    } break;
    case 12: {
        unsigned char *g = row + (x / 2) * 3;
        g[x % 2] = (unsigned char)(v >> 4);
        g[2] = (unsigned char)((g[2] & ~(15u << (4 * (x % 2)))) | ((v & 15u) << (4 * (x % 2))));
    } break;
    default: row[x] = (unsigned char)v; break;
    }
}

static const dhpsf_pixfmt_info *fmt(uint32_t f)
{
    const dhpsf_pixfmt_info *i = dhpsf_pixfmt_find(f);
    assert_non_null(i);
    return i;
}

/* -------------------------------------------------------------- table */

static void test_table(void **state)
{
    const dhpsf_pixfmt_info *f;
    int i, n = 0;
    (void)state;
    for (i = 0; (f = dhpsf_pixfmt_at(i)) != NULL; i++, n++) {
        char name[5];
        int k;
        assert_ptr_equal(dhpsf_pixfmt_find(f->fourcc), f);
        for (k = 0; k < 4; k++) name[k] = (char)(f->fourcc >> (8 * k));
        name[4] = '\0';
        for (k = 3; k > 0 && name[k] == ' '; k--) name[k] = '\0';
        assert_string_equal(name, f->name);
        assert_int_equal(dhpsf_pixfmt_fourcc_from_name(f->name), f->fourcc);
        assert_true(f->bits == 8 || f->bits == 10 || f->bits == 12 || f->bits == 16);
        assert_true(f->max_planes == (f->layout == DHPSF_PIXFMT_RGB || f->layout == DHPSF_PIXFMT_BAYER ? 3 : 1));
        assert_true((f->cfa != DHPSF_CFA_NONE) == (f->layout == DHPSF_PIXFMT_BAYER));
    }
    assert_int_equal(n, 38);
    assert_null(dhpsf_pixfmt_at(-1));
    assert_null(dhpsf_pixfmt_find(DHPSF_FOURCC('M', 'J', 'P', 'G')));
    assert_int_equal(dhpsf_pixfmt_fourcc_from_name("Y10"), DHPSF_PIX_Y10);
    assert_int_equal(dhpsf_pixfmt_fourcc_from_name(""), 0);
    assert_int_equal(dhpsf_pixfmt_fourcc_from_name("GREYS"), 0);
    assert_int_equal(dhpsf_pixfmt_fourcc_from_name(NULL), 0);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_RGGB, 8, 0), DHPSF_PIX_SRGGB8);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_GRBG, 10, 0), DHPSF_PIX_SGRBG10);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_BGGR, 16, 0), DHPSF_PIX_SBGGR16);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_RGGB, 10, 1), DHPSF_PIX_SRGGB10P);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_GBRG, 12, 1), DHPSF_PIX_SGBRG12P);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_RGGB, 8, 1), 0);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_RGGB, 14, 0), 0);
    assert_int_equal(dhpsf_pixfmt_bayer_fourcc(DHPSF_CFA_NONE, 8, 0), 0);
    assert_int_equal(dhpsf_pixfmt_cfa_from_name("RGGB"), DHPSF_CFA_RGGB);
    assert_int_equal(dhpsf_pixfmt_cfa_from_name("BGGR"), DHPSF_CFA_BGGR);
    assert_int_equal(dhpsf_pixfmt_cfa_from_name("rggb"), DHPSF_CFA_NONE);
    assert_int_equal(dhpsf_pixfmt_cfa_from_name(NULL), DHPSF_CFA_NONE);
    assert_int_equal(fmt(DHPSF_PIX_SGRBG10)->cfa, DHPSF_CFA_GRBG);
    assert_int_equal(fmt(DHPSF_PIX_SBGGR8)->cfa, DHPSF_CFA_BGGR);
    assert_int_equal(fmt(DHPSF_PIX_NV12M)->mem_planes, 2);
}

static void test_sizes(void **state)
{
    int w;
    (void)state;
    for (w = 1; w < 20; w++) {
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_GREY), w), w);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_Y12), w), 2 * w);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_Y10P), w), (w + 3) / 4 * 5);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_SRGGB12P), w), (w + 1) / 2 * 3);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_UYVY), w), 2 * w);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_BGR24), w), 3 * w);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_NV21), w), w);
        assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_SBGGR16), w), 2 * w);
    }
    assert_int_equal(dhpsf_pixfmt_line_bytes(fmt(DHPSF_PIX_GREY), 0), 0);
    assert_int_equal(dhpsf_pixfmt_line_bytes(NULL, 10), 0);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_GREY), 0, 64, 48, 100), 47 * 100 + 64);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_Y10P), 0, 6, 3, 10), 2 * 10 + 10);
    /* NV12 in one buffer: 48 Y rows, 24 CbCr rows */
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_NV12), 0, 64, 48, 100), 71 * 100 + 64);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_NV12), 0, 63, 47, 100), (47 + 24 - 1) * 100 + 64);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_NV12), 1, 64, 48, 100), 0);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_NV12M), 0, 64, 48, 100), 47 * 100 + 64);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_NV12M), 1, 64, 48, 100), 23 * 100 + 64);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_GREY), 0, 64, 48, 63), 0); /* stride below a row */
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_GREY), 1, 64, 48, 64), 0);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_GREY), 0, 64, 0, 64), 0);
    assert_int_equal(dhpsf_pixfmt_frame_bytes(fmt(DHPSF_PIX_GREY), 0, 64, 3, (size_t)-1 / 2), 0); /* overflow */
}

static void test_reflect(void **state)
{
    static const int n5[] = {2, 1, 0, 1, 2, 3, 4, 3, 2, 1, 0, 1};
    int i;
    (void)state;
    for (i = -2; i < 10; i++) assert_int_equal(dhpsf_pixfmt_reflect(i, 5), n5[i + 2]);
    assert_int_equal(dhpsf_pixfmt_reflect(-1, 2), 1);
    assert_int_equal(dhpsf_pixfmt_reflect(2, 2), 0);
    assert_int_equal(dhpsf_pixfmt_reflect(-1, 1), 0);
    assert_int_equal(dhpsf_pixfmt_reflect(7, 1), 0);
    assert_int_equal(dhpsf_pixfmt_reflect(-1000001, 7), dhpsf_pixfmt_reflect(-1000001 + 12 * 100000, 7));
    /* the mirror keeps the Bayer phase: i and reflect(i) have the same parity */
    for (i = -9; i < 20; i++) assert_int_equal((dhpsf_pixfmt_reflect(i, 8) - i) & 1, 0);
}

/* ----------------------------------------------------------- unpacking */

static void test_mono_unpacking(void **state)
{
    static const uint32_t mono[] = {DHPSF_PIX_GREY, DHPSF_PIX_Y10, DHPSF_PIX_Y12, DHPSF_PIX_Y16, DHPSF_PIX_Y10P,
                                    DHPSF_PIX_Y12P, DHPSF_PIX_NV12, DHPSF_PIX_NV21M};
    unsigned char row[64];
    float out[20 + GUARD];
    unsigned v[20];
    size_t k;
    int w, x, g;
    (void)state;
    for (k = 0; k < sizeof mono / sizeof mono[0]; k++) {
        const dhpsf_pixfmt_info *f = fmt(mono[k]);
        for (w = 1; w <= 20; w++) {
            float *o[3] = {out, NULL, NULL};
            memset(row, 0x5a, sizeof row);
            for (x = 0; x < w; x++) {
                v[x] = rnd((unsigned)f->bits);
                if (x == 0) v[x] = (1u << f->bits) - 1u; /* the top bit survives */
                pack(row, x, v[x], f->packing);
            }
            for (g = 0; g < 20 + GUARD; g++) out[g] = CANARY;
            assert_int_equal(dhpsf_pixfmt_convert_row(f, w, 0, NULL, row, NULL, 1, o), DHPSF_OK);
            for (x = 0; x < w; x++) assert_true(out[x] == (float)v[x]);
            for (g = w; g < 20 + GUARD; g++) assert_true(out[g] == CANARY);
            {
                uint16_t o16[20 + GUARD];
                uint16_t *p16[3] = {o16, NULL, NULL};
                for (g = 0; g < 20 + GUARD; g++) o16[g] = 0xbeef;
                assert_int_equal(dhpsf_pixfmt_convert_row_u16(f, w, 0, NULL, row, NULL, 1, p16), DHPSF_OK);
                for (x = 0; x < w; x++) assert_int_equal(o16[x], v[x]);
                for (g = w; g < 20 + GUARD; g++) assert_int_equal(o16[g], 0xbeef);
            }
        }
    }
    /* little-endian on every host */
    row[0] = 0x34;
    row[1] = 0x12;
    {
        float *o[3] = {out, NULL, NULL};
        assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_Y16), 1, 0, NULL, row, NULL, 1, o), DHPSF_OK);
        assert_true(out[0] == 4660.0f);
    }
}

static void test_yuv_and_rgb(void **state)
{
    unsigned char row[3 * 16];
    float r[16], g[16], b[16];
    float *one[3] = {g, NULL, NULL}, *three[3] = {r, g, b};
    int x;
    (void)state;
    for (x = 0; x < 32; x++) row[x] = (unsigned char)(x % 2 ? 200 + x / 2 : x / 2); /* Y at even bytes */
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_YUYV), 16, 3, NULL, row, NULL, 1, one), DHPSF_OK);
    for (x = 0; x < 16; x++) assert_true(g[x] == (float)x);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_UYVY), 16, 3, NULL, row, NULL, 1, one), DHPSF_OK);
    for (x = 0; x < 16; x++) assert_true(g[x] == (float)(200 + x));
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_YUYV), 16, 0, NULL, row, NULL, 3, three), DHPSF_ERR_FORMAT);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_NV12), 16, 0, NULL, row, NULL, 3, three), DHPSF_ERR_FORMAT);
    for (x = 0; x < 48; x++) row[x] = (unsigned char)x;
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_RGB24), 16, 0, NULL, row, NULL, 3, three), DHPSF_OK);
    for (x = 0; x < 16; x++) {
        assert_true(r[x] == (float)(3 * x) && g[x] == (float)(3 * x + 1) && b[x] == (float)(3 * x + 2));
    }
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_BGR24), 16, 0, NULL, row, NULL, 3, three), DHPSF_OK);
    for (x = 0; x < 16; x++) {
        assert_true(b[x] == (float)(3 * x) && g[x] == (float)(3 * x + 1) && r[x] == (float)(3 * x + 2));
    }
    /* one plane of RGB is green, the calibration's depth channel */
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_BGR24), 16, 0, NULL, row, NULL, 1, one), DHPSF_OK);
    for (x = 0; x < 16; x++) assert_true(g[x] == (float)(3 * x + 1));
    /* argument errors */
    assert_int_equal(dhpsf_pixfmt_convert_row(NULL, 16, 0, NULL, row, NULL, 1, one), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 0, 0, NULL, row, NULL, 1, one), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 4, -1, NULL, row, NULL, 1, one), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 4, 0, NULL, row, NULL, 2, one), DHPSF_ERR_FORMAT);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 4, 0, NULL, row, NULL, 3, three), DHPSF_ERR_FORMAT);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_SRGGB8), 4, 0, NULL, row, row, 1, one), DHPSF_ERR_ARG);
    one[0] = NULL;
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 4, 0, NULL, row, NULL, 1, one), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_row(fmt(DHPSF_PIX_GREY), 4, 0, NULL, row, NULL, 1, NULL), DHPSF_ERR_ARG);
    {
        uint16_t r16[16], g16[16], b16[16];
        uint16_t *t16[3] = {r16, g16, b16};
        assert_int_equal(dhpsf_pixfmt_convert_row_u16(fmt(DHPSF_PIX_BGR24), 16, 0, NULL, row, NULL, 3, t16), DHPSF_OK);
        for (x = 0; x < 16; x++) assert_true(b16[x] == 3 * x && g16[x] == 3 * x + 1 && r16[x] == 3 * x + 2);
        for (x = 0; x < 32; x++) row[x] = (unsigned char)(x % 2 ? 7 : x);
        assert_int_equal(dhpsf_pixfmt_convert_row_u16(fmt(DHPSF_PIX_UYVY), 16, 0, NULL, row, NULL, 1, t16), DHPSF_OK);
        for (x = 0; x < 16; x++) assert_int_equal(r16[x], 7);
        assert_int_equal(dhpsf_pixfmt_convert_row_u16(fmt(DHPSF_PIX_YUYV), 16, 0, NULL, row, NULL, 3, t16),
                         DHPSF_ERR_FORMAT);
        assert_int_equal(dhpsf_pixfmt_convert_row_u16(fmt(DHPSF_PIX_SRGGB8), 4, 0, row, row, NULL, 1, t16),
                         DHPSF_ERR_ARG);
    }
}

/* ------------------------------------------------------------ demosaic */

#define MW 23
#define MH 17

static const uint32_t bayer_all[] = {
    DHPSF_PIX_SRGGB8,   DHPSF_PIX_SGRBG8,   DHPSF_PIX_SGBRG8,   DHPSF_PIX_SBGGR8,   DHPSF_PIX_SRGGB10,
    DHPSF_PIX_SGRBG10,  DHPSF_PIX_SGBRG10,  DHPSF_PIX_SBGGR10,  DHPSF_PIX_SRGGB12,  DHPSF_PIX_SGRBG12,
    DHPSF_PIX_SGBRG12,  DHPSF_PIX_SBGGR12,  DHPSF_PIX_SRGGB16,  DHPSF_PIX_SGRBG16,  DHPSF_PIX_SGBRG16,
    DHPSF_PIX_SBGGR16,  DHPSF_PIX_SRGGB10P, DHPSF_PIX_SGRBG10P, DHPSF_PIX_SGBRG10P, DHPSF_PIX_SBGGR10P,
    DHPSF_PIX_SRGGB12P, DHPSF_PIX_SGRBG12P, DHPSF_PIX_SGBRG12P, DHPSF_PIX_SBGGR12P};
#define N_BAYER (sizeof bayer_all / sizeof bayer_all[0])

/* Colour (0 R, 1 G, 2 B) of site (x, y) for a pattern, from its name. */
static int site_colour(int cfa, int x, int y)
{
    static const char *const names[] = {"", "RGGB", "GRBG", "GBRG", "BGGR"};
    char c = names[cfa][2 * (y & 1) + (x & 1)];
    return c == 'R' ? 0 : (c == 'G' ? 1 : 2);
}

typedef struct {
    int w, h;
    size_t stride;
    unsigned char data[MH * 64];
    unsigned v[MH][MW];
} mosaic;

static void make_mosaic(mosaic *m, const dhpsf_pixfmt_info *f, int w, int h, unsigned (*val)(int c, int x, int y))
{
    int x, y;
    m->w = w;
    m->h = h;
    m->stride = dhpsf_pixfmt_line_bytes(f, w) + 3; /* odd padding */
    memset(m->data, 0xee, sizeof m->data);
    for (y = 0; y < h; y++)
        for (x = 0; x < w; x++) {
            m->v[y][x] = val(site_colour(f->cfa, x, y), x, y) & ((1u << f->bits) - 1u);
            pack(m->data + (size_t)y * m->stride, x, m->v[y][x], f->packing);
        }
}

/* Brute force: a measured colour is kept; a missing one is the mean of the
 * same-colour sites among the 8 mirrored neighbours, each counted as often
 * as the mirror lands on it. */
static double reference(const mosaic *m, int cfa, int c, int x, int y)
{
    double sum = 0.0;
    int n = 0, dx, dy;
    if (site_colour(cfa, x, y) == c) return m->v[y][x];
    for (dy = -1; dy <= 1; dy++)
        for (dx = -1; dx <= 1; dx++) {
            int xx = dhpsf_pixfmt_reflect(x + dx, m->w), yy = dhpsf_pixfmt_reflect(y + dy, m->h);
            if ((dx || dy) && site_colour(cfa, x + dx, y + dy) == c) {
                sum += m->v[yy][xx];
                n++;
            }
        }
    return sum / n;
}

static unsigned val_random(int c, int x, int y)
{
    (void)c;
    (void)x;
    (void)y;
    return rnd(16);
}

static unsigned val_flat_colour(int c, int x, int y)
{
    (void)x;
    (void)y;
    return c == 0 ? 200u : (c == 1 ? 30u : 111u); /* fits 8 bits */
}

/* below 256 over the mosaic, so every bit depth holds it */
static unsigned val_linear(int c, int x, int y) { return (unsigned)(20 + 5 * c + 3 * x + 2 * y + c * x); }

static void convert_frame(const dhpsf_pixfmt_info *f, const mosaic *m, int planes, int band, float out[3][MH][MW])
{
    dhpsf_pixfmt_image img;
    int y0, c;
    img.fourcc = f->fourcc;
    img.width = m->w;
    img.height = m->h;
    img.data = m->data;
    img.stride = m->stride;
    img.size = (size_t)(m->h - 1) * m->stride + dhpsf_pixfmt_line_bytes(f, m->w);
    for (y0 = 0; y0 < m->h; y0 += band) {
        int rows = m->h - y0 < band ? m->h - y0 : band;
        float *o[3];
        dhpsf_band b;
        for (c = 0; c < 3; c++) o[c] = &out[c][y0][0];
        assert_int_equal(dhpsf_pixfmt_convert_band(&img, planes, y0, rows, o, MW, &b), DHPSF_OK);
        assert_int_equal(b.type, DHPSF_SAMPLE_F32);
        assert_int_equal(b.rows, rows);
        assert_int_equal(b.row_stride, MW * sizeof(float));
        assert_ptr_equal(b.plane[0], o[0]);
    }
}

static void convert_frame_u16(const dhpsf_pixfmt_info *f, const mosaic *m, int planes, int band,
                              uint16_t out[3][MH][MW])
{
    dhpsf_pixfmt_image img;
    int y0, c;
    img.fourcc = f->fourcc;
    img.width = m->w;
    img.height = m->h;
    img.data = m->data;
    img.stride = m->stride;
    img.size = (size_t)(m->h - 1) * m->stride + dhpsf_pixfmt_line_bytes(f, m->w);
    for (y0 = 0; y0 < m->h; y0 += band) {
        int rows = m->h - y0 < band ? m->h - y0 : band;
        uint16_t *o[3];
        dhpsf_band b;
        for (c = 0; c < 3; c++) o[c] = &out[c][y0][0];
        assert_int_equal(dhpsf_pixfmt_convert_band_u16(&img, planes, y0, rows, o, MW, &b), DHPSF_OK);
        assert_int_equal(b.type, DHPSF_SAMPLE_U16);
        assert_int_equal(b.row_stride, MW * sizeof(uint16_t));
        assert_ptr_equal(b.plane[planes - 1], o[planes - 1]);
    }
}

static void test_demosaic_reference(void **state)
{
    static float out[3][MH][MW], one[3][MH][MW];
    static uint16_t out16[3][MH][MW], one16[3][MH][MW];
    static const int sizes[][2] = {{MW, MH}, {22, 16}, {2, 2}, {3, 5}, {1, 1}, {5, 1}};
    static mosaic m;
    size_t k, s;
    int x, y, c;
    (void)state;
    for (k = 0; k < N_BAYER; k++) {
        const dhpsf_pixfmt_info *f = fmt(bayer_all[k]);
        for (s = 0; s < sizeof sizes / sizeof sizes[0]; s++) {
            int w = sizes[s][0], h = sizes[s][1];
            make_mosaic(&m, f, w, h, val_random);
            convert_frame(f, &m, 3, h, out);
            convert_frame(f, &m, 1, h, one);
            convert_frame_u16(f, &m, 3, h, out16);
            convert_frame_u16(f, &m, 1, 3, one16);
            for (y = 0; y < h; y++)
                for (x = 0; x < w; x++) {
                    for (c = 0; c < 3; c++) {
                        const double ref = reference(&m, f->cfa, c, x, y);
                        if (out[c][y][x] != (float)ref)
                            fail_msg("%s %dx%d colour %d at (%d,%d): %g, want %g", f->name, w, h, c, x, y,
                                     out[c][y][x], ref);
                        /* integers: the mean rounded half up */
                        if (out16[c][y][x] != (uint16_t)floor(ref + 0.5))
                            fail_msg("%s %dx%d u16 colour %d at (%d,%d): %u, want %g", f->name, w, h, c, x, y,
                                     out16[c][y][x], floor(ref + 0.5));
                    }
                    assert_true(one[0][y][x] == out[1][y][x]); /* one plane = green */
                    assert_int_equal(one16[0][y][x], out16[1][y][x]);
                }
        }
    }
}

static void test_demosaic_exact_fields(void **state)
{
    static float out[3][MH][MW];
    static mosaic m;
    size_t k;
    int x, y, c;
    (void)state;
    for (k = 0; k < N_BAYER; k++) {
        const dhpsf_pixfmt_info *f = fmt(bayer_all[k]);
        /* constant colours: exact everywhere, borders included */
        make_mosaic(&m, f, MW, MH, val_flat_colour);
        convert_frame(f, &m, 3, 4, out);
        for (y = 0; y < MH; y++)
            for (x = 0; x < MW; x++) {
                assert_true(out[0][y][x] == (float)val_flat_colour(0, x, y));
                assert_true(out[1][y][x] == (float)val_flat_colour(1, x, y));
                assert_true(out[2][y][x] == (float)val_flat_colour(2, x, y));
            }
        /* linear colour fields: exact away from the 1-px border */
        make_mosaic(&m, f, MW, MH, val_linear);
        convert_frame(f, &m, 3, 5, out);
        for (y = 1; y < MH - 1; y++)
            for (x = 1; x < MW - 1; x++)
                for (c = 0; c < 3; c++) assert_true(out[c][y][x] == (float)val_linear(c, x, y));
    }
}

static void test_demosaic_bands_and_rows(void **state)
{
    static float whole[3][MH][MW], banded[3][MH][MW];
    static mosaic m;
    static const int bands[] = {1, 2, 3, 7, 16};
    size_t k, b;
    int y, c;
    (void)state;
    for (k = 0; k < N_BAYER; k++) {
        const dhpsf_pixfmt_info *f = fmt(bayer_all[k]);
        make_mosaic(&m, f, MW, MH, val_random);
        convert_frame(f, &m, 3, MH, whole);
        for (b = 0; b < sizeof bands / sizeof bands[0]; b++) {
            static uint16_t w16[3][MH][MW], b16[3][MH][MW];
            convert_frame(f, &m, 3, bands[b], banded);
            assert_memory_equal(whole, banded, sizeof whole);
            convert_frame_u16(f, &m, 3, MH, w16);
            convert_frame_u16(f, &m, 3, bands[b], b16);
            assert_memory_equal(w16, b16, sizeof w16);
        }
        /* the row API with three row pointers, as a line-buffer caller uses it */
        for (y = 0; y < MH; y++) {
            float r[MW + GUARD], g[MW + GUARD], bl[MW + GUARD];
            float *o[3] = {r, g, bl};
            const unsigned char *rows = m.data;
            int i;
            for (i = 0; i < MW + GUARD; i++) r[i] = g[i] = bl[i] = CANARY;
            assert_int_equal(dhpsf_pixfmt_convert_row(f, MW, y, rows + (size_t)dhpsf_pixfmt_reflect(y - 1, MH) * m.stride,
                                                      rows + (size_t)y * m.stride,
                                                      rows + (size_t)dhpsf_pixfmt_reflect(y + 1, MH) * m.stride, 3, o),
                             DHPSF_OK);
            for (c = 0; c < 3; c++) assert_memory_equal(o[c], whole[c][y], sizeof(float) * MW);
            for (i = MW; i < MW + GUARD; i++) assert_true(r[i] == CANARY && g[i] == CANARY && bl[i] == CANARY);
        }
    }
}

/* ---------------------------------------------------------- bands/views */

static void test_image_check(void **state)
{
    static unsigned char buf[1000];
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, 10, 10, buf, 12, 9 * 12 + 10};
    (void)state;
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_OK);
    img.size--;
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_ERR_SIZE);
    img.size++;
    img.stride = 9;
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_ERR_SIZE);
    img.stride = 12;
    img.fourcc = DHPSF_FOURCC('M', 'J', 'P', 'G');
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_ERR_FORMAT);
    img.fourcc = DHPSF_PIX_GREY;
    img.data = NULL;
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_ERR_ARG);
    img.data = buf;
    img.height = 0;
    assert_int_equal(dhpsf_pixfmt_image_check(&img), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_image_check(NULL), DHPSF_ERR_ARG);
}

/* An output stride the band's rows cannot all be reached with is refused
 * (it once made the converter write far outside the caller's buffer). */
static void test_convert_stride_overflow(void **state)
{
    static unsigned char buf[10 * 10];
    static float out[10 * 10];
    float *o[3] = {out, NULL, NULL};
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, 10, 10, buf, 10, sizeof buf};
    dhpsf_band b;
    (void)state;
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 10, o, 10, &b), DHPSF_OK);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 2, o, SIZE_MAX / 2, &b), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 3, o, SIZE_MAX / 8, &b), DHPSF_ERR_ARG);
}

static void test_band_direct(void **state)
{
    static unsigned char buf[4096];
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, 16, 8, buf + 64, 40, 7 * 40 + 16};
    float out[16 * 8];
    float *o[3] = {out, out, out};
    dhpsf_band b;
    int i;
    (void)state;
    for (i = 0; i < (int)sizeof buf; i++) buf[i] = (unsigned char)i;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 2, 3, &b), DHPSF_OK);
    assert_ptr_equal(b.plane[0], buf + 64 + 2 * 40);
    assert_int_equal(b.type, DHPSF_SAMPLE_U8);
    assert_int_equal(b.rows, 3);
    assert_int_equal(b.pixel_stride, 1);
    assert_int_equal(b.row_stride, 40);
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 6, 3, &b), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, -1, 3, &b), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 3, 0, 3, &b), DHPSF_ERR_FORMAT);
    img.fourcc = DHPSF_PIX_UYVY;
    img.size = 7 * 40 + 32;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), DHPSF_OK);
    assert_ptr_equal(b.plane[0], buf + 65);
    assert_int_equal(b.pixel_stride, 2);
    img.fourcc = DHPSF_PIX_BGR24;
    img.stride = 48;
    img.size = 7 * 48 + 48;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 3, 1, 2, &b), DHPSF_OK);
    assert_ptr_equal(b.plane[0], buf + 64 + 48 + 2);
    assert_ptr_equal(b.plane[1], buf + 64 + 48 + 1);
    assert_ptr_equal(b.plane[2], buf + 64 + 48);
    assert_int_equal(b.pixel_stride, 3);
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 1, 2, &b), DHPSF_OK);
    assert_ptr_equal(b.plane[0], buf + 64 + 48 + 1);
    /* 16-bit: in place on a little-endian host with even stride and address */
    img.fourcc = DHPSF_PIX_Y10;
    img.stride = 40;
    img.size = 7 * 40 + 32;
    {
        const uint16_t one = 1;
        int le = *(const unsigned char *)&one == 1;
        assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), le ? DHPSF_OK : DHPSF_ERR_FORMAT);
        if (le) assert_int_equal(b.type, DHPSF_SAMPLE_U16);
    }
    img.stride = 41;
    img.size = 7 * 41 + 32;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), DHPSF_ERR_FORMAT);
    img.data = buf + 65;
    img.stride = 40;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), DHPSF_ERR_FORMAT);
    /* the conversions that need work say so; the converter does them */
    img.data = buf + 64;
    img.fourcc = DHPSF_PIX_SRGGB8;
    img.size = 7 * 40 + 16;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), DHPSF_ERR_FORMAT);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 8, o, 16, &b), DHPSF_OK);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 8, o, 15, &b), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 4, 5, o, 16, &b), DHPSF_ERR_ARG);
    img.fourcc = DHPSF_PIX_Y10P;
    img.size = 7 * 40 + 20;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, 8, &b), DHPSF_ERR_FORMAT);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, 8, o, 16, NULL), DHPSF_OK);
    img.fourcc = DHPSF_PIX_YUYV;
    img.size = 7 * 40 + 32;
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 3, 0, 8, o, 16, &b), DHPSF_ERR_FORMAT);
}

/* A direct band and a converted band are the same input to the core. */
static void test_direct_equals_converted(void **state)
{
    static unsigned char frame[300 * 200];
    static float conv[300 * 200];
    static const uint32_t fmts[] = {DHPSF_PIX_GREY, DHPSF_PIX_NV12, DHPSF_PIX_Y16};
    dhpsf_pixfmt_image img;
    dhpsf_band direct, converted;
    size_t k;
    int x, y;
    (void)state;
    for (k = 0; k < sizeof fmts / sizeof fmts[0]; k++) {
        const dhpsf_pixfmt_info *f = fmt(fmts[k]);
        float *o[3] = {conv, NULL, NULL};
        size_t stride = dhpsf_pixfmt_line_bytes(f, 120) + 10;
        const uint16_t one = 1;
        if (f->packing == 16 && *(const unsigned char *)&one != 1) continue; /* converted on big-endian hosts */
        for (y = 0; y < 100; y++)
            for (x = 0; x < 120; x++) pack(frame + (size_t)y * stride, x, rnd((unsigned)f->bits), f->packing);
        img.fourcc = f->fourcc;
        img.width = 120;
        img.height = 100;
        img.data = frame;
        img.stride = stride;
        img.size = sizeof frame;
        assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 10, 50, &direct), DHPSF_OK);
        assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 10, 50, o, 120, &converted), DHPSF_OK);
        for (y = 0; y < 50; y++)
            for (x = 0; x < 120; x++) {
                const unsigned char *row = (const unsigned char *)direct.plane[0] + (size_t)y * direct.row_stride;
                double v = direct.type == DHPSF_SAMPLE_U8 ? row[(size_t)x * direct.pixel_stride]
                                                          : ((const uint16_t *)(const void *)row)[x];
                assert_true(conv[(size_t)y * 120 + (size_t)x] == (float)v);
            }
    }
}

/* dhpsf_process_image (the core's camera-format entry, which the capture
 * port, the GStreamer element and the Python module use): a converted
 * format in bands of any height gives exactly what the whole frame
 * converted at once and pushed as one band gives; a format read in place
 * needs no scratch; every refusal. */
static void test_process_image(void **state)
{
    enum { W = 160, H = 96, T = 64 };
    static unsigned char frame[H * 400];
    static float conv[W * H];
    static uint16_t conv16[W * H];
    tu_calib cal;
    tu_ws ws;
    dhpsf_config cfg = tu_config(W, T, 4);
    dhpsf_ctx *ctx;
    dhpsf_pixfmt_image img;
    dhpsf_band band;
    dhpsf_sink sink;
    tu_capture ref, got;
    dhpsf_grid g;
    float *scratch;
    size_t need;
    int x, y, k;
    const int bands[] = {1, 7, 32, H};
    const dhpsf_pixfmt_info *f = fmt(DHPSF_PIX_SRGGB10);
    (void)state;
    tu_calib_default(&cal);
    ctx = tu_ctx_new(&ws, &cfg, &cal.cal, NULL);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, H, &g), DHPSF_OK);
    img.fourcc = f->fourcc;
    img.width = W;
    img.height = H;
    img.stride = dhpsf_pixfmt_line_bytes(f, W) + 6;
    img.data = frame;
    img.size = (size_t)H * img.stride;
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) pack(frame + (size_t)y * img.stride, x, 200 + rnd(9), f->packing);
    /* the reference: the whole frame converted, then one band */
    if (tu_fixed()) {
        uint16_t *o[3] = {conv16, NULL, NULL};
        assert_int_equal(dhpsf_pixfmt_convert_band_u16(&img, 1, 0, H, o, W, &band), DHPSF_OK);
    } else {
        float *o[3] = {conv, NULL, NULL};
        assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, H, o, W, &band), DHPSF_OK);
    }
    tu_capture_init(&ref, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&ref, &sink);
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    need = dhpsf_image_scratch_bytes(f->fourcc, W, 1, 32);
    assert_int_equal(need, (size_t)W * 32 * (tu_fixed() ? 2 : 4));
    scratch = tu_xmalloc(dhpsf_image_scratch_bytes(f->fourcc, W, 1, H) + 8);
    for (k = 0; k < (int)(sizeof bands / sizeof bands[0]); k++) {
        tu_capture_init(&got, W, H, 1, g.cols, g.rows);
        tu_capture_sink(&got, &sink);
        assert_int_equal(dhpsf_process_image(ctx, &img, &sink, bands[k], scratch,
                                             dhpsf_image_scratch_bytes(f->fourcc, W, 1, bands[k])), DHPSF_OK);
        assert_int_equal(got.errors, 0);
        assert_true(tu_capture_complete(&got, 0));
        assert_memory_equal(got.depth, ref.depth, sizeof(float) * W * H);
        assert_memory_equal(got.restored[0], ref.restored[0], sizeof(float) * W * H);
        tu_capture_free(&got);
    }
    /* refusals */
    tu_capture_init(&got, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&got, &sink);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, scratch, need - 1), DHPSF_ERR_SIZE);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, NULL, need), DHPSF_ERR_SIZE);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, (char *)scratch + 2, need), DHPSF_ERR_ALIGN);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 0, scratch, need), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_image(ctx, NULL, &sink, 32, scratch, need), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_process_image(NULL, &img, &sink, 32, scratch, need), DHPSF_ERR_ARG);
    img.width = W - 2;
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, scratch, need), DHPSF_ERR_FRAME_SIZE);
    img.width = W;
    img.size = img.stride * (H - 1);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, scratch, need), DHPSF_ERR_SIZE);
    assert_int_equal(dhpsf_image_scratch_bytes(f->fourcc, W, 2, 32), 0);
    assert_int_equal(dhpsf_image_scratch_bytes(0x12345678u, W, 1, 32), 0);
    assert_int_equal(dhpsf_image_scratch_bytes(f->fourcc, W, 1, 0), 0);
    /* read in place: no scratch at all, the same as its band */
    img.fourcc = DHPSF_PIX_GREY;
    img.stride = W + 3;
    img.size = (size_t)H * img.stride;
    assert_int_equal(dhpsf_pixfmt_band_direct(&img, 1, 0, H, &band), DHPSF_OK);
    tu_capture_free(&ref);
    tu_capture_init(&ref, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&ref, &sink);
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    tu_capture_free(&got);
    tu_capture_init(&got, W, H, 1, g.cols, g.rows);
    tu_capture_sink(&got, &sink);
    assert_int_equal(dhpsf_process_image(ctx, &img, &sink, 32, NULL, 0), DHPSF_OK);
    assert_memory_equal(got.depth, ref.depth, sizeof(float) * W * H);
    tu_capture_free(&got);
    tu_capture_free(&ref);
    free(scratch);
    tu_ws_free(&ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_table),
        cmocka_unit_test(test_sizes),
        cmocka_unit_test(test_reflect),
        cmocka_unit_test(test_mono_unpacking),
        cmocka_unit_test(test_yuv_and_rgb),
        cmocka_unit_test(test_demosaic_reference),
        cmocka_unit_test(test_demosaic_exact_fields),
        cmocka_unit_test(test_demosaic_bands_and_rows),
        cmocka_unit_test(test_image_check),
        cmocka_unit_test(test_convert_stride_overflow),
        cmocka_unit_test(test_band_direct),
        cmocka_unit_test(test_direct_equals_converted),
        cmocka_unit_test(test_process_image),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
