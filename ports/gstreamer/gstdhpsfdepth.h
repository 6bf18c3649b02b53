/* dhpsfdepth: a GStreamer 1.x element around the dhpsf core (docs/gstreamer.md).
 *
 *   sink    video/x-raw GRAY8 | GRAY16_LE | RGB, video/x-bayer (8/10/12/16 bit)
 *   depth   video/x-raw GRAY16_LE, depth in depth-unit (0.1 mm or 1 mm), 0 = invalid
 *   image   the restored all-in-focus image (input's format; RGB for Bayer)
 *   conf    video/x-raw GRAY16_LE, confidence × 100, saturating
 *   sigma   video/x-raw GRAY16_LE, the depth's 1-σ error bar in 0.01 mm
 *           (σ × 100 rounded, 1..65535), 0 exactly where depth is 0
 *
 * image, conf and sigma are written only while linked. The element is a port: it
 * allocates (workspace, frame buffers) and talks to GStreamer; the core it
 * drives allocates nothing. */
#ifndef DHPSF_GST_DHPSFDEPTH_H
#define DHPSF_GST_DHPSFDEPTH_H

#include <gst/base/gstflowcombiner.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include "dhpsf/dhpsf.h"
#include "dhpsf/threads.h"

G_BEGIN_DECLS

#define GST_TYPE_DHPSF_DEPTH (gst_dhpsf_depth_get_type())
G_DECLARE_FINAL_TYPE(GstDhpsfDepth, gst_dhpsf_depth, GST, DHPSF_DEPTH, GstElement)

/* Depth sample units on the depth pad: codes per millimetre. */
typedef enum {
    GST_DHPSF_DEPTH_UNIT_TENTH_MM = 10, /* 0.1 mm, as dhpsf-stream --z16 */
    GST_DHPSF_DEPTH_UNIT_MM = 1         /* 1 mm, the ROS 16UC1 convention */
} GstDhpsfDepthUnit;

/* Settings as the properties hold them (0 = the calibration's or the core's default). */
typedef struct {
    gchar *calibration;
    gfloat conf_min, wiener_snr, wiener_sigma, max_sigma;
    gint tile, q, median, threads;
    GstDhpsfDepthUnit depth_unit;
} GstDhpsfDepthSettings;

struct _GstDhpsfDepth {
    GstElement parent;
    GstPad *sinkpad, *depthpad, *imagepad, *confpad, *sigmapad;
    GstFlowCombiner *flow;

    GstDhpsfDepthSettings set;  /* under the object lock */
    gboolean settings_changed;  /* under the object lock */

    /* streaming thread only */
    dhpsf_calib_buf *cb;
    gchar *cal_loaded_from;     /* the calibration property cb was loaded from */
    guint32 fourcc;             /* pixfmt.h fourcc of the negotiated input */
    gint width, height;
    gsize in_stride;            /* Bayer: stride without a GstVideoMeta */
    gboolean bayer;
    GstVideoInfo in_info, depth_info, image_info;
    GstCaps *in_caps;
    GstCaps *failed_caps;       /* refused with an error already posted */
    GstSegment segment;
    gboolean have_segment;

    void *ws;
    gsize ws_size;
    dhpsf_threads *pool;        /* the core's runner; NULL for one worker */
    gint pool_asked;            /* the threads property pool was made for; -1 none yet */
    dhpsf_ctx *ctx;
    dhpsf_config cfg_asked;     /* what ws/ctx were made for */
    gint codes_per_mm;
    float *scratch;             /* rows converted for the core (dhpsf_process_image) */
    gsize scratch_n;            /* its bytes */
};

G_END_DECLS
#endif
