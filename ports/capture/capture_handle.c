/* The back-end-neutral half of include/dhpsf/capture.h, below the
 * back-ends: the default format list they negotiate with, the calls on an
 * open handle (through its ops), the callback loop, and captured frames
 * into the core. Nothing here knows a back-end (ports/capture/capture.c does). */
#include "capture_ops.h"

/* Raw grey deepest first, raw Bayer, then what an ISP makes of a frame. */
static const uint32_t default_formats[] = {
    DHPSF_PIX_Y16,     DHPSF_PIX_Y12,     DHPSF_PIX_Y12P,     DHPSF_PIX_Y10,     DHPSF_PIX_Y10P,
    DHPSF_PIX_GREY,    DHPSF_PIX_SRGGB16, DHPSF_PIX_SGRBG16,  DHPSF_PIX_SGBRG16, DHPSF_PIX_SBGGR16,
    DHPSF_PIX_SRGGB12, DHPSF_PIX_SGRBG12, DHPSF_PIX_SGBRG12,  DHPSF_PIX_SBGGR12, DHPSF_PIX_SRGGB12P,
    DHPSF_PIX_SGRBG12P, DHPSF_PIX_SGBRG12P, DHPSF_PIX_SBGGR12P, DHPSF_PIX_SRGGB10, DHPSF_PIX_SGRBG10,
    DHPSF_PIX_SGBRG10, DHPSF_PIX_SBGGR10, DHPSF_PIX_SRGGB10P, DHPSF_PIX_SGRBG10P, DHPSF_PIX_SGBRG10P,
    DHPSF_PIX_SBGGR10P, DHPSF_PIX_SRGGB8, DHPSF_PIX_SGRBG8,   DHPSF_PIX_SGBRG8,  DHPSF_PIX_SBGGR8,
    DHPSF_PIX_NV12,    DHPSF_PIX_NV21,    DHPSF_PIX_NV12M,    DHPSF_PIX_NV21M,   DHPSF_PIX_YUYV,
    DHPSF_PIX_UYVY,    DHPSF_PIX_RGB24,   DHPSF_PIX_BGR24};

const uint32_t *dhpsf_capture_default_formats(int *n)
{
    if (n) *n = (int)(sizeof default_formats / sizeof default_formats[0]);
    return default_formats;
}

const dhpsf_capture_info *dhpsf_capture_get_info(const dhpsf_capture *cap)
{
    return cap ? cap->ops->info(cap) : NULL;
}

dhpsf_err dhpsf_capture_start(dhpsf_capture *cap)
{
    return cap ? cap->ops->start(cap) : DHPSF_ERR_ARG;
}

int dhpsf_capture_next(dhpsf_capture *cap, dhpsf_capture_frame *frame, int timeout_ms)
{
    return cap && frame ? cap->ops->next(cap, frame, timeout_ms) : DHPSF_ERR_ARG;
}

dhpsf_err dhpsf_capture_release(dhpsf_capture *cap, const dhpsf_capture_frame *frame)
{
    return cap && frame ? cap->ops->release(cap, frame) : DHPSF_ERR_ARG;
}

dhpsf_err dhpsf_capture_stop(dhpsf_capture *cap)
{
    return cap ? cap->ops->stop(cap) : DHPSF_ERR_ARG;
}

void dhpsf_capture_close(dhpsf_capture *cap)
{
    if (cap) cap->ops->close(cap);
}

const dhpsf_capture_stats *dhpsf_capture_get_stats(const dhpsf_capture *cap)
{
    return cap ? cap->ops->stats(cap) : NULL;
}

const char *dhpsf_capture_error(const dhpsf_capture *cap)
{
    return cap ? cap->ops->error(cap) : "no capture handle";
}

int dhpsf_capture_run(dhpsf_capture *cap, long max_frames, int timeout_ms, dhpsf_capture_fn fn, void *user)
{
    long done = 0;
    if (!cap || !fn || max_frames < 0) return DHPSF_ERR_ARG;
    while (max_frames == 0 || done < max_frames) {
        dhpsf_capture_frame f;
        int r = dhpsf_capture_next(cap, &f, timeout_ms), stop;
        dhpsf_err e;
        if (r != DHPSF_OK) return r;
        stop = fn(user, &f);
        e = dhpsf_capture_release(cap, &f);
        if (e) return e;
        done++;
        if (stop) break;
    }
    return DHPSF_OK;
}

/* ------------------------------------------------ frames into the core */

dhpsf_err dhpsf_capture_frame_image(const dhpsf_capture_frame *frame, dhpsf_pixfmt_image *img)
{
    if (!frame || !img || frame->mem_planes < 1) return DHPSF_ERR_ARG;
    img->fourcc = frame->fourcc;
    img->width = frame->width;
    img->height = frame->height;
    img->data = frame->plane[0].data;
    img->stride = frame->plane[0].stride;
    img->size = frame->plane[0].bytesused;
    return dhpsf_pixfmt_image_check(img);
}

size_t dhpsf_capture_scratch_floats(uint32_t fourcc, int width, int planes, int band_rows)
{
    const size_t bytes = dhpsf_image_scratch_bytes(fourcc, width, planes, band_rows);
    return (bytes + sizeof(float) - 1) / sizeof(float);
}

/* The frame's plane 0 as an image, into the core's own entry. */
dhpsf_err dhpsf_capture_process(dhpsf_ctx *ctx, const dhpsf_capture_frame *frame, const dhpsf_sink *sink,
                                int band_rows, float *scratch, size_t scratch_floats, int *converted)
{
    dhpsf_pixfmt_image img;
    dhpsf_band band;
    dhpsf_err e;
    if (converted) *converted = 0;
    if (!ctx || !frame) return DHPSF_ERR_ARG;
    e = dhpsf_capture_frame_image(frame, &img);
    if (e) return e;
    if (converted)
        *converted = dhpsf_pixfmt_band_direct(&img, dhpsf_get_config(ctx)->planes, 0, img.height, &band) != DHPSF_OK;
    return dhpsf_process_image(ctx, &img, sink, band_rows, scratch, scratch_floats * sizeof(float));
}
