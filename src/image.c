/* A camera-format frame into the core (dhpsf_process_image, pixfmt.h): in
 * place where the core can read the format, else converted band by band
 * into the caller's scratch in the build's input type. The same for every
 * port (capture, GStreamer, Python): none of them converts a whole frame. */
#include <stdint.h>
#include "dhpsf/pixfmt.h"

#if DHPSF_FIXED
typedef uint16_t in_sample;     /* the fixed core takes no float band */
#else
typedef float in_sample;
#endif

size_t dhpsf_image_scratch_bytes(uint32_t fourcc, int width, int planes, int band_rows)
{
    const dhpsf_pixfmt_info *f = dhpsf_pixfmt_find(fourcc);
    if (!f || width < 1 || width > (1 << 20) || band_rows < 1 || band_rows > (1 << 20) ||
        (planes != 1 && planes != 3) || planes > f->max_planes)
        return 0;
    if ((size_t)band_rows > SIZE_MAX / sizeof(in_sample) / (size_t)planes / (size_t)width) return 0;
    return sizeof(in_sample) * (size_t)planes * (size_t)width * (size_t)band_rows;
}

static dhpsf_err convert(const dhpsf_pixfmt_image *img, int planes, int y, int rows, in_sample *scratch,
                         size_t plane_n, dhpsf_band *band)
{
    in_sample *out[3];
    int c;
    for (c = 0; c < 3; c++) out[c] = scratch + (size_t)(c < planes ? c : 0) * plane_n;
#if DHPSF_FIXED
    return dhpsf_pixfmt_convert_band_u16(img, planes, y, rows, out, (size_t)img->width, band);
#else
    return dhpsf_pixfmt_convert_band(img, planes, y, rows, out, (size_t)img->width, band);
#endif
}

dhpsf_err dhpsf_process_image(dhpsf_ctx *ctx, const dhpsf_pixfmt_image *img, const dhpsf_sink *sink,
                              int band_rows, void *scratch, size_t scratch_bytes)
{
    const dhpsf_config *cfg;
    dhpsf_band band;
    dhpsf_err e;
    size_t need;
    int planes, y;
    if (!ctx || !img) return DHPSF_ERR_ARG;
    e = dhpsf_pixfmt_image_check(img);
    if (e) return e;
    cfg = dhpsf_get_config(ctx);
    if (!cfg) return DHPSF_ERR_ARG;   /* not an initialised context */
    planes = cfg->planes;
    if (img->width != cfg->width) return DHPSF_ERR_FRAME_SIZE;
    if (dhpsf_pixfmt_band_direct(img, planes, 0, img->height, &band) == DHPSF_OK)
        return dhpsf_process_frame(ctx, &band, sink);
    need = dhpsf_image_scratch_bytes(img->fourcc, img->width, planes, band_rows);
    if (need == 0) return band_rows < 1 ? DHPSF_ERR_ARG : DHPSF_ERR_FORMAT;
    if (!scratch || scratch_bytes < need) return DHPSF_ERR_SIZE;
    if ((uintptr_t)scratch % sizeof(float)) return DHPSF_ERR_ALIGN;
    e = dhpsf_frame_begin(ctx, img->height, sink);
    if (e) return e;
    for (y = 0; y < img->height; y += band_rows) {
        const int rows = img->height - y < band_rows ? img->height - y : band_rows;
        e = convert(img, planes, y, rows, (in_sample *)scratch, (size_t)img->width * (size_t)band_rows, &band);
        if (!e) e = dhpsf_push_rows(ctx, &band);
        if (e) return e;
    }
    return dhpsf_frame_end(ctx);
}
