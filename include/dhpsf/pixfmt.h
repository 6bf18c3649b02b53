/*
 * dhpsf pixel formats: camera frames (V4L2 / libcamera / a sensor's line
 * buffer) to the planes the core processes. Pure functions of the core: no
 * allocation, no state, no printing; every buffer belongs to the caller.
 *
 * Formats are named by their V4L2 fourcc (the same 32-bit values as
 * <linux/videodev2.h>, defined here so firmware needs no Linux headers).
 *
 * What comes out, and why:
 *  - 1 plane, the "depth plane": Y for grey and YUV formats, green for RGB
 *    and Bayer formats. The calibration's depth table is the green channel's
 *    (dhpsf.h, dhpsf_calib.channels), and mixing R, G and B into a luma
 *    would blend three differently rotated PSFs. Bayer: bilinear green
 *    (measured green sites kept, the others the mean of their 4 neighbours).
 *  - 3 planes, R, G, B: RGB24/BGR24 as they are, Bayer by bilinear
 *    demosaic. YUV formats give 1 plane only (DHPSF_ERR_FORMAT for 3).
 *  - Values are the sensor's numbers, never rescaled: 8-bit formats give
 *    0..255, Y10 and 10-bit Bayer 0..1023, Y16 0..65535 (the core is
 *    indifferent to scale; the restored image comes back in these units).
 *  - Multi-byte containers (Y10/Y12/Y16, 10/12/16-bit Bayer) are
 *    little-endian, as V4L2 defines them, on every host. MIPI CSI-2 packed
 *    formats: 10 bits = 4 pixels in 5 bytes (4 high bytes, then the four
 *    2-bit remainders, pixel 0 in the lowest bits); 12 bits = 2 pixels in
 *    3 bytes (2 high bytes, then the two 4-bit remainders, pixel 0 low).
 *
 * Streaming: a row of a Bayer frame needs its neighbour rows. The row
 * converter takes the three source rows y-1, y, y+1 explicitly, so a caller
 * holding only a few lines (a sensor FIFO, a DMA ring) converts band by band;
 * dhpsf_pixfmt_convert_band does the same over a frame held in memory.
 * Every converter comes twice: float (exact) and _u16 (integers only, for
 * the fixed-point build and firmware without an FPU).
 * Frame edges are mirrored without repeating the edge sample (row -1 is row
 * 1, column w is column w-2), which keeps the colour phase of the mosaic.
 */
#ifndef DHPSF_PIXFMT_H
#define DHPSF_PIXFMT_H

#include <stddef.h>
#include <stdint.h>
#include "dhpsf/dhpsf.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DHPSF_FOURCC(a, b, c, d) \
    ((uint32_t)(a) | ((uint32_t)(b) << 8) | ((uint32_t)(c) << 16) | ((uint32_t)(d) << 24))

/* Grey: 8 bit; 10/12/16 bit in 16-bit little-endian containers; MIPI packed. */
#define DHPSF_PIX_GREY DHPSF_FOURCC('G', 'R', 'E', 'Y')
#define DHPSF_PIX_Y10 DHPSF_FOURCC('Y', '1', '0', ' ')
#define DHPSF_PIX_Y12 DHPSF_FOURCC('Y', '1', '2', ' ')
#define DHPSF_PIX_Y16 DHPSF_FOURCC('Y', '1', '6', ' ')
#define DHPSF_PIX_Y10P DHPSF_FOURCC('Y', '1', '0', 'P')
#define DHPSF_PIX_Y12P DHPSF_FOURCC('Y', '1', '2', 'P')
/* YUV: packed 4:2:2, semi-planar 4:2:0 (one buffer or two: NV12M/NV21M). */
#define DHPSF_PIX_YUYV DHPSF_FOURCC('Y', 'U', 'Y', 'V')
#define DHPSF_PIX_UYVY DHPSF_FOURCC('U', 'Y', 'V', 'Y')
#define DHPSF_PIX_NV12 DHPSF_FOURCC('N', 'V', '1', '2')
#define DHPSF_PIX_NV21 DHPSF_FOURCC('N', 'V', '2', '1')
#define DHPSF_PIX_NV12M DHPSF_FOURCC('N', 'M', '1', '2')
#define DHPSF_PIX_NV21M DHPSF_FOURCC('N', 'M', '2', '1')
/* RGB, 8 bits per channel, interleaved. */
#define DHPSF_PIX_RGB24 DHPSF_FOURCC('R', 'G', 'B', '3')
#define DHPSF_PIX_BGR24 DHPSF_FOURCC('B', 'G', 'R', '3')
/* Bayer, named by the colours of the first two rows' first two pixels. */
#define DHPSF_PIX_SBGGR8 DHPSF_FOURCC('B', 'A', '8', '1')
#define DHPSF_PIX_SGBRG8 DHPSF_FOURCC('G', 'B', 'R', 'G')
#define DHPSF_PIX_SGRBG8 DHPSF_FOURCC('G', 'R', 'B', 'G')
#define DHPSF_PIX_SRGGB8 DHPSF_FOURCC('R', 'G', 'G', 'B')
#define DHPSF_PIX_SBGGR10 DHPSF_FOURCC('B', 'G', '1', '0')
#define DHPSF_PIX_SGBRG10 DHPSF_FOURCC('G', 'B', '1', '0')
#define DHPSF_PIX_SGRBG10 DHPSF_FOURCC('B', 'A', '1', '0')
#define DHPSF_PIX_SRGGB10 DHPSF_FOURCC('R', 'G', '1', '0')
#define DHPSF_PIX_SBGGR12 DHPSF_FOURCC('B', 'G', '1', '2')
#define DHPSF_PIX_SGBRG12 DHPSF_FOURCC('G', 'B', '1', '2')
#define DHPSF_PIX_SGRBG12 DHPSF_FOURCC('B', 'A', '1', '2')
#define DHPSF_PIX_SRGGB12 DHPSF_FOURCC('R', 'G', '1', '2')
#define DHPSF_PIX_SBGGR16 DHPSF_FOURCC('B', 'Y', 'R', '2')
#define DHPSF_PIX_SGBRG16 DHPSF_FOURCC('G', 'B', '1', '6')
#define DHPSF_PIX_SGRBG16 DHPSF_FOURCC('G', 'R', '1', '6')
#define DHPSF_PIX_SRGGB16 DHPSF_FOURCC('R', 'G', '1', '6')
#define DHPSF_PIX_SBGGR10P DHPSF_FOURCC('p', 'B', 'A', 'A')
#define DHPSF_PIX_SGBRG10P DHPSF_FOURCC('p', 'G', 'A', 'A')
#define DHPSF_PIX_SGRBG10P DHPSF_FOURCC('p', 'g', 'A', 'A')
#define DHPSF_PIX_SRGGB10P DHPSF_FOURCC('p', 'R', 'A', 'A')
#define DHPSF_PIX_SBGGR12P DHPSF_FOURCC('p', 'B', 'C', 'C')
#define DHPSF_PIX_SGBRG12P DHPSF_FOURCC('p', 'G', 'C', 'C')
#define DHPSF_PIX_SGRBG12P DHPSF_FOURCC('p', 'g', 'C', 'C')
#define DHPSF_PIX_SRGGB12P DHPSF_FOURCC('p', 'R', 'C', 'C')

/* Colour filter arrays: the colours of (x, y) = (0,0), (1,0), (0,1), (1,1). */
typedef enum {
    DHPSF_CFA_NONE = 0,
    DHPSF_CFA_RGGB = 1,
    DHPSF_CFA_GRBG = 2,
    DHPSF_CFA_GBRG = 3,
    DHPSF_CFA_BGGR = 4
} dhpsf_cfa;

typedef enum {
    DHPSF_PIXFMT_MONO = 1,      /* one grey sample per pixel */
    DHPSF_PIXFMT_YUV422 = 2,    /* YUYV / UYVY: Y every second byte */
    DHPSF_PIXFMT_YUV420SP = 3,  /* NV12 / NV21 (+M): a Y plane, then CbCr */
    DHPSF_PIXFMT_RGB = 4,       /* 3 bytes per pixel */
    DHPSF_PIXFMT_BAYER = 5      /* one colour per pixel, 2x2 pattern */
} dhpsf_pixfmt_layout;

/* What a format is. Entries live in a const table inside the library. */
typedef struct {
    uint32_t fourcc;
    const char *name;       /* "GREY", "RG10", "pRAA" ...: the fourcc as text, trailing blanks cut */
    const char *desc;       /* e.g. "Bayer RGGB 10-bit MIPI packed" */
    int layout;             /* dhpsf_pixfmt_layout */
    int bits;               /* significant bits per sample: 8, 10, 12 or 16 */
    int packing;            /* storage of one sample: 8 (a byte), 16 (LE 16-bit container),
                               10 or 12 (MIPI CSI-2 packed) */
    int cfa;                /* dhpsf_cfa, DHPSF_CFA_NONE unless Bayer */
    int mem_planes;         /* memory planes of a frame: 1, or 2 for NV12M/NV21M */
    int max_planes;         /* output planes available: 1, or 3 (RGB, Bayer) */
} dhpsf_pixfmt_info;

/* The format with that fourcc, or NULL when the library cannot convert it. */
DHPSF_API const dhpsf_pixfmt_info *dhpsf_pixfmt_find(uint32_t fourcc);

/* The i-th supported format (0-based), NULL past the end: for listing. */
DHPSF_API const dhpsf_pixfmt_info *dhpsf_pixfmt_at(int i);

/* Fourcc from text: 1..4 characters, blank-padded ("Y10" = "Y10 "). Returns
 * 0 for an empty or longer string. Says nothing about support: see _find. */
DHPSF_API uint32_t dhpsf_pixfmt_fourcc_from_name(const char *name);

/* The Bayer format of a pattern, bit depth (8, 10, 12, 16) and packing
 * (0 = unpacked, 1 = MIPI packed, 10 and 12 bits only); 0 if none exists. */
DHPSF_API uint32_t dhpsf_pixfmt_bayer_fourcc(dhpsf_cfa cfa, int bits, int packed);

/* "RGGB", "GRBG", "GBRG", "BGGR" (exact, upper case) → the pattern; else NONE. */
DHPSF_API dhpsf_cfa dhpsf_pixfmt_cfa_from_name(const char *name);

/* Fewest bytes one row of `width` pixels occupies in memory plane 0 (the
 * smallest valid stride); 0 for width < 1. Packed formats round up to whole
 * groups (4 pixels for 10-bit, 2 for 12-bit). */
DHPSF_API size_t dhpsf_pixfmt_line_bytes(const dhpsf_pixfmt_info *f, int width);

/*
 * Fewest bytes memory plane `plane` of a complete frame occupies given the
 * stride of that plane: (rows − 1)·stride + the last row's bytes. Plane 0 of
 * single-buffer NV12/NV21 holds Y then CbCr (height + ceil(height/2) rows);
 * plane 1 of NV12M/NV21M holds CbCr (ceil(height/2) rows). 0 for a bad
 * argument. A capture port compares a buffer's bytesused with this to find
 * short frames.
 */
DHPSF_API size_t dhpsf_pixfmt_frame_bytes(const dhpsf_pixfmt_info *f, int plane, int width, int height,
                                size_t stride);

/* Mirror index i into [0, n) without repeating the edge: -1 → 1, n → n-2.
 * For n == 1 every i maps to 0. For rows or columns of any format. */
DHPSF_API int dhpsf_pixfmt_reflect(int i, int n);

/*
 * One row of output from source rows of memory plane 0, as float or (_u16)
 * as uint16.
 *   y:      the row's index in the frame (its parity selects the Bayer phase);
 *   above, below: rows y-1 and y+1 (mirrored at the frame edges, see
 *           dhpsf_pixfmt_reflect); read only for Bayer formats, may be NULL
 *           otherwise;
 *   planes: 1 (the depth plane) or 3 (R, G, B);
 *   out:    planes pointers to `width` samples each.
 * The float converter is exact (means of 2 or 4 samples keep their
 * fractions). _u16 rounds the means half up, (a + b + 1) / 2 and
 * (a + b + c + d + 2) / 4, and uses no floating point: it is what the
 * fixed-point build of the core takes (its bands cannot be F32), and what a
 * firmware without an FPU calls (with --gc-sections the float converters
 * are not linked). Each source row must hold
 * dhpsf_pixfmt_line_bytes(f, width) bytes; no alignment is required.
 * Errors: DHPSF_ERR_ARG (NULL, width < 1, y < 0), DHPSF_ERR_FORMAT (planes
 * not 1 or 3, or 3 for a grey or YUV format).
 */
DHPSF_API dhpsf_err dhpsf_pixfmt_convert_row(const dhpsf_pixfmt_info *f, int width, int y, const void *above,
                                       const void *row, const void *below, int planes, float *const out[3]);
DHPSF_API dhpsf_err dhpsf_pixfmt_convert_row_u16(const dhpsf_pixfmt_info *f, int width, int y, const void *above,
                                       const void *row, const void *below, int planes, uint16_t *const out[3]);

/* A frame (or the rows of one) in memory: memory plane 0 only, which holds
 * every sample the conversions read (the Y plane of YUV formats). */
typedef struct {
    uint32_t fourcc;
    int width, height;      /* the frame's size in pixels */
    const void *data;       /* first byte of row 0 */
    size_t stride;          /* bytes from a row to the next, >= dhpsf_pixfmt_line_bytes */
    size_t size;            /* bytes readable from data (for NV12: the whole buffer or just Y) */
} dhpsf_pixfmt_image;

/* Validates img: DHPSF_ERR_ARG (NULL, sizes < 1), DHPSF_ERR_FORMAT
 * (unsupported fourcc), DHPSF_ERR_SIZE (stride below a row, or size below
 * (height − 1)·stride + one row). The band functions call it. */
DHPSF_API dhpsf_err dhpsf_pixfmt_image_check(const dhpsf_pixfmt_image *img);

/*
 * Describes rows [y0, y0 + rows) of img as a band for dhpsf_push_rows,
 * pointing into img->data (no copy), when the format allows it:
 *   planes 1: GREY, YUYV, UYVY, NV12(M), NV21(M), RGB24, BGR24 (green) as
 *             U8; Y10, Y12, Y16 as U16 on a little-endian host when data and
 *             stride are 2-byte aligned;
 *   planes 3: RGB24, BGR24.
 * DHPSF_ERR_FORMAT when it does not (Bayer, MIPI packed, a big-endian host,
 * misaligned 16-bit rows): convert with dhpsf_pixfmt_convert_band(_u16) instead.
 * DHPSF_ERR_ARG for rows outside the frame.
 */
DHPSF_API dhpsf_err dhpsf_pixfmt_band_direct(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                   dhpsf_band *band);

/*
 * Converts rows [y0, y0 + rows) of img into planes of float or (_u16, see
 * dhpsf_pixfmt_convert_row_u16) uint16: row r of plane c goes to
 * out[c] + r·out_stride (out_stride in samples, >= width). Bayer rows read
 * their neighbours y0-1 and y0+rows from img as well (mirrored at the frame
 * edges), so consecutive bands give exactly the whole-frame result. If band
 * is not NULL it receives the band describing out (F32 or U16), ready for
 * dhpsf_push_rows. Errors as dhpsf_pixfmt_image_check and _convert_row,
 * DHPSF_ERR_ARG for rows outside the frame or out_stride < width.
 */
DHPSF_API dhpsf_err dhpsf_pixfmt_convert_band(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                        float *const out[3], size_t out_stride, dhpsf_band *band);
DHPSF_API dhpsf_err dhpsf_pixfmt_convert_band_u16(const dhpsf_pixfmt_image *img, int planes, int y0, int rows,
                                        uint16_t *const out[3], size_t out_stride, dhpsf_band *band);

/*
 * A whole frame in a camera format straight into the core: img is processed
 * with ctx as dhpsf_process_frame would process its planes (ctx's
 * configuration decides planes 1 or 3), the outputs leave through sink.
 * Where dhpsf_pixfmt_band_direct can describe img the core reads it in
 * place and scratch is not touched; otherwise band_rows rows at a time are
 * converted into scratch, in the build's own input type (float in the float
 * build, uint16 in the fixed one, which takes no float band), then pushed.
 * scratch: caller-owned, 4-byte aligned, at least
 * dhpsf_image_scratch_bytes(fourcc, width, planes, band_rows) bytes; may be
 * NULL for a format read in place. band_rows: 1 or more (8..64 is typical).
 * Errors: as dhpsf_pixfmt_image_check; DHPSF_ERR_FRAME_SIZE (width not the
 * context's); DHPSF_ERR_SIZE (scratch too small or missing where needed);
 * DHPSF_ERR_ALIGN (scratch misaligned); those of dhpsf_process_frame.
 */
DHPSF_API dhpsf_err dhpsf_process_image(dhpsf_ctx *ctx, const dhpsf_pixfmt_image *img, const dhpsf_sink *sink,
                                        int band_rows, void *scratch, size_t scratch_bytes);
/* Bytes of scratch dhpsf_process_image needs for that format, width, planes
 * (1 or 3) and band_rows (>= 1) in this build; 0 for an unsupported format
 * or a bad argument. Formats read in place need none but get the same
 * answer (a misaligned 16-bit frame falls back to converting). */
DHPSF_API size_t dhpsf_image_scratch_bytes(uint32_t fourcc, int width, int planes, int band_rows);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_PIXFMT_H */
