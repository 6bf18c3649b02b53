/* The GStreamer element dhpsfdepth under GstHarness (no pipeline, no
 * hardware): caps negotiation on every pad, depth and restored samples equal
 * to the library's for the same frame (a padded stride, RGB, Bayer),
 * timestamps and metadata passed through, nothing computed or failing when
 * the image pad is not linked, and missing/bad calibrations and frames
 * smaller than a tile ending as element errors that name the cause. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <cmocka.h>

#include <gst/check/gstharness.h>
#include <gst/gst.h>
#include <gst/video/video.h>

#include "dhpsf/dhpsf.h"
#include "dhpsf/pixfmt.h"
#include "gstdhpsfdepth.h"

#define W 256
#define H 160
#define TILE 64
#define SIGMA 1.3

/* ---------------------------------------------------------------- scene */

/* tests/support/testutil.c's camera, made here to keep the test free of the CMocka
 * helpers' float paths: z 950..1050 mm, θ 5..175°, p 6.5..7.5 px. */
static float cal_z[21], cal_th[21], cal_p[21];
static dhpsf_calib cal;
static char *cal_text;

static void make_calibration(void)
{
    int i, len;
    for (i = 0; i < 21; i++) {
        cal_z[i] = 950.0f + 5.0f * (float)i;
        cal_th[i] = 5.0f + 8.5f * (float)i;
        cal_p[i] = 6.5f + 0.05f * (float)i;
    }
    memset(&cal, 0, sizeof cal);
    cal.n = 21;
    cal.z_mm = cal_z;
    cal.theta_deg = cal_th;
    cal.p_px = cal_p;
    cal.sigma_px = (float)SIGMA;
    cal.theta_min_deg = cal_th[0];
    cal.theta_max_deg = cal_th[20];
    cal.p_min_px = cal_p[0];
    cal.p_max_px = cal_p[20];
    len = dhpsf_calib_format(&cal, NULL, 0);
    assert_true(len > 0);
    cal_text = malloc((size_t)len + 1);
    assert_int_equal(dhpsf_calib_format(&cal, cal_text, (size_t)len + 1), len);
}

static uint32_t rng = 12345u;
static double urand(void)
{
    rng = rng * 1664525u + 1013904223u;
    return (double)(rng >> 8) / 16777216.0;
}

/* A coded frame: random discs, each seen through the lobe pair of the depth
 * of its half of the frame (left 975 mm, right 1025 mm), 0..255. */
static void make_scene(float *out)
{
    static float tex[W * H];
    int i, x, y, k;
    for (i = 0; i < W * H; i++) tex[i] = 128.0f;
    for (k = 0; k < 900; k++) {
        double cx = urand() * W, cy = urand() * H, r = 1.5 + 10.0 * urand() * urand(), v = 20.0 + 215.0 * urand();
        for (y = (int)(cy - r); y <= (int)(cy + r); y++)
            for (x = (int)(cx - r); x <= (int)(cx + r); x++)
                if (x >= 0 && y >= 0 && x < W && y < H && (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r * r)
                    tex[y * W + x] = (float)v;
    }
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++) {
            double z = x < W / 2 ? 975.0 : 1025.0;
            double th = (5.0 + 8.5 * (z - 950.0) / 5.0) * M_PI / 180.0, p = 6.5 + 0.05 * (z - 950.0) / 5.0;
            double acc = 0.0, wsum = 0.0;
            int s, dy, dx;
            /* two Gaussian lobes at ±p along θ, sampled on a 7×7 window each */
            for (s = -1; s <= 1; s += 2)
                for (dy = -4; dy <= 4; dy++)
                    for (dx = -4; dx <= 4; dx++) {
                        double ox = s * p * cos(th), oy = s * p * sin(th);
                        int sx = x + (int)lround(ox) + dx, sy = y + (int)lround(oy) + dy;
                        double ex = dx + lround(ox) - ox, ey = dy + lround(oy) - oy;
                        double wgt = exp(-(ex * ex + ey * ey) / (2.0 * SIGMA * SIGMA));
                        sx = dhpsf_pixfmt_reflect(sx, W);
                        sy = dhpsf_pixfmt_reflect(sy, H);
                        acc += wgt * tex[sy * W + sx];
                        wsum += wgt;
                    }
            out[y * W + x] = (float)(acc / wsum);
        }
}

static uint8_t frame8[W * H];

/* ------------------------------------------------------- the library's answer */

typedef struct {
    uint16_t depth[W * H];
    float restored[3][W * H];
} lib_out;

/* What the core makes of the frame in `img` (any format pixfmt converts). */
static void library_outputs(const dhpsf_pixfmt_image *img, int planes, int depth_only, lib_out *o)
{
    dhpsf_config cfg;
    dhpsf_framebuf fb;
    dhpsf_sink sink;
    dhpsf_band band;
    dhpsf_ctx *ctx;
    static float depth[W * H], conv[3][W * H];
    float *outp[3] = {conv[0], conv[1], conv[2]};
    void *ws = NULL;
    size_t size;
    int c;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = W;
    cfg.planes = planes;
    cfg.depth_only = depth_only;
    cfg.tile_w = cfg.tile_h = TILE;
    assert_int_equal(dhpsf_config_resolve(&cfg, &cal), DHPSF_OK);
    size = dhpsf_workspace_size(&cfg, &cal);
    assert_int_equal(posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, size), 0);
    assert_int_equal(dhpsf_init(ws, size, &cfg, &cal, &ctx), DHPSF_OK);
    memset(&fb, 0, sizeof fb);
    fb.width = W;
    fb.height = H;
    fb.depth_mm = depth;
    fb.depth_stride = W;
    for (c = 0; c < planes && !depth_only; c++) fb.restored[c] = o->restored[c];
    fb.restored_stride = W;
    dhpsf_framebuf_sink(&fb, &sink);
    if (dhpsf_pixfmt_band_direct(img, planes, 0, H, &band) != DHPSF_OK)
        assert_int_equal(dhpsf_pixfmt_convert_band(img, planes, 0, H, outp, W, &band), DHPSF_OK);
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_int_equal(fb.overflow, 0);
    dhpsf_depth_to_u16(depth, (size_t)W * H, 10.0f, o->depth);
    free(ws);
}

/* ------------------------------------------------------------- harness */

static GstHarness *new_harness(const char *caps, const char *srcpad)
{
    /* the harness starts the element at once: the calibration goes in first */
    GstElement *e = gst_element_factory_make("dhpsfdepth", NULL);
    GstHarness *h;
    g_object_set(e, "calibration", cal_text, "tile", TILE, NULL);
    h = gst_harness_new_with_element(e, "sink", srcpad);
    gst_object_unref(e);
    gst_harness_set_src_caps_str(h, caps);
    return h;
}

/* A buffer holding frame8 (as grey, rgb or a mosaic) with rows `stride`
 * bytes apart and, when padded, a GstVideoMeta saying so. */
static GstBuffer *frame_buffer(GstVideoFormat fmt, int bpp, size_t stride, int with_meta)
{
    GstBuffer *b = gst_buffer_new_allocate(NULL, stride * H, NULL);
    GstMapInfo m;
    int x, y, c;
    assert_true(gst_buffer_map(b, &m, GST_MAP_WRITE));
    memset(m.data, 0xA5, m.size);
    for (y = 0; y < H; y++)
        for (x = 0; x < W; x++)
            for (c = 0; c < bpp; c++) {
                unsigned v = frame8[y * W + x];
                if (bpp == 2) m.data[y * stride + 2 * (size_t)x + (size_t)c] = (uint8_t)(c ? v >> 4 : (v << 4) & 255u);
                else m.data[y * stride + (size_t)x * bpp + (size_t)c] = (uint8_t)v;
            }
    gst_buffer_unmap(b, &m);
    if (with_meta) {
        gsize off[4] = {0};
        gint st[4] = {(gint)stride};
        gst_buffer_add_video_meta_full(b, GST_VIDEO_FRAME_FLAG_NONE, fmt, W, H, 1, off, st);
    }
    GST_BUFFER_PTS(b) = 40 * GST_MSECOND;
    GST_BUFFER_DURATION(b) = 33 * GST_MSECOND;
    GST_BUFFER_OFFSET(b) = 7;
    return b;
}

static void check_samples_u16(GstBuffer *b, const uint16_t *want)
{
    GstMapInfo m;
    int i, diff = 0;
    assert_true(gst_buffer_map(b, &m, GST_MAP_READ));
    /* GRAY16_LE of width 256: rows are 512 bytes, no padding */
    assert_int_equal(m.size, (size_t)W * H * 2);
    for (i = 0; i < W * H; i++) {
        uint16_t v = (uint16_t)(m.data[2 * i] | (m.data[2 * i + 1] << 8));
        if (v != want[i]) diff++;
    }
    gst_buffer_unmap(b, &m);
    assert_int_equal(diff, 0);
}

static int count_valid(const uint16_t *d)
{
    int i, n = 0;
    for (i = 0; i < W * H; i++) n += d[i] != 0;
    return n;
}

static void assert_caps(GstPad *pad, const char *format)
{
    GstCaps *caps = gst_pad_get_current_caps(pad);
    GstVideoInfo vi;
    assert_non_null(caps);
    assert_true(gst_video_info_from_caps(&vi, caps));
    assert_string_equal(gst_video_format_to_string(GST_VIDEO_INFO_FORMAT(&vi)), format);
    assert_int_equal(GST_VIDEO_INFO_WIDTH(&vi), W);
    assert_int_equal(GST_VIDEO_INFO_HEIGHT(&vi), H);
    assert_int_equal(GST_VIDEO_INFO_FPS_N(&vi), 30);
    assert_int_equal(GST_VIDEO_INFO_FPS_D(&vi), 1);
    gst_caps_unref(caps);
}

/* ---------------------------------------------------------------- tests */

#define CAPS_GRAY8 "video/x-raw,format=GRAY8,width=256,height=160,framerate=30/1"

/* GRAY8 with a padded stride: depth caps, samples, timestamps, meta. */
static void test_gray8_depth_equals_library(void **state)
{
    static lib_out want;
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, W, H, frame8, W, W * H};
    GstHarness *h = new_harness(CAPS_GRAY8, "depth");
    GstBuffer *in = frame_buffer(GST_VIDEO_FORMAT_GRAY8, 1, W + 24, 1), *out;
    GstCaps *ref_caps = gst_caps_from_string("timestamp/x-test");
    GstReferenceTimestampMeta *rm;
    (void)state;
    gst_buffer_add_reference_timestamp_meta(in, ref_caps, 123456789, GST_CLOCK_TIME_NONE);
    library_outputs(&img, 1, 1, &want);
    assert_true(count_valid(want.depth) > W * H / 4); /* the scene has depth to compare */
    assert_int_equal(gst_harness_push(h, in), GST_FLOW_OK);
    out = gst_harness_pull(h);
    assert_non_null(out);
    assert_caps(h->sinkpad, "GRAY16_LE");
    check_samples_u16(out, want.depth);
    assert_int_equal(GST_BUFFER_PTS(out), 40 * GST_MSECOND);
    assert_int_equal(GST_BUFFER_DURATION(out), 33 * GST_MSECOND);
    assert_int_equal(GST_BUFFER_OFFSET(out), 7);
    rm = gst_buffer_get_reference_timestamp_meta(out, ref_caps);
    assert_non_null(rm);
    assert_int_equal(rm->timestamp, 123456789);
    /* the output's layout is its own, not the input's padded one */
    assert_true(gst_buffer_get_video_meta(out) == NULL || gst_buffer_get_video_meta(out)->stride[0] == 2 * W);
    gst_buffer_unref(out);
    gst_caps_unref(ref_caps);
    gst_harness_teardown(h);
}

/* The image pad not linked: depth only (no restoration workspace), no error. */
static void test_image_not_linked(void **state)
{
    GstHarness *h = new_harness(CAPS_GRAY8, "depth");
    GstDhpsfDepth *d = GST_DHPSF_DEPTH(h->element);
    GstBuffer *out;
    int i;
    (void)state;
    for (i = 0; i < 3; i++) {
        assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_GRAY8, 1, W, 0)), GST_FLOW_OK);
        out = gst_harness_pull(h);
        assert_non_null(out);
        gst_buffer_unref(out);
    }
    assert_false(gst_pad_is_linked(d->imagepad));
    assert_int_equal(d->cfg_asked.depth_only, 1);
    gst_harness_teardown(h);
}

/* Image and confidence linked: the restored image equals the library's,
 * the depth is unchanged, the confidence pad is GRAY16_LE. */
static void test_gray16_image_and_conf(void **state)
{
    static lib_out want;
    static uint16_t frame16[W * H];
    dhpsf_pixfmt_image img = {DHPSF_PIX_Y16, W, H, frame16, 2 * W, 2 * W * H};
    GstHarness *h = new_harness("video/x-raw,format=GRAY16_LE,width=256,height=160,framerate=30/1", "depth");
    GstHarness *hi = gst_harness_new_with_element(h->element, NULL, "image");
    GstHarness *hc = gst_harness_new_with_element(h->element, NULL, "conf");
    GstBuffer *out;
    GstMapInfo m;
    int i, diff = 0, conf_nonzero = 0;
    (void)state;
    for (i = 0; i < W * H; i++) frame16[i] = (uint16_t)(frame8[i] << 4);
    library_outputs(&img, 1, 0, &want);
    assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_GRAY16_LE, 2, 2 * W, 0)), GST_FLOW_OK);
    out = gst_harness_pull(h);
    check_samples_u16(out, want.depth);
    gst_buffer_unref(out);
    assert_caps(hi->sinkpad, "GRAY16_LE");
    assert_caps(hc->sinkpad, "GRAY16_LE");
    out = gst_harness_pull(hi);
    assert_true(gst_buffer_map(out, &m, GST_MAP_READ));
    for (i = 0; i < W * H; i++) {
        float r = want.restored[0][i];
        unsigned q = !(r > 0.0f) ? 0u : r >= 65535.0f ? 65535u : (unsigned)lrintf(r);
        if ((unsigned)(m.data[2 * i] | (m.data[2 * i + 1] << 8)) != q) diff++;
    }
    gst_buffer_unmap(out, &m);
    assert_int_equal(diff, 0);
    assert_int_equal(GST_BUFFER_PTS(out), 40 * GST_MSECOND);
    gst_buffer_unref(out);
    out = gst_harness_pull(hc);
    assert_true(gst_buffer_map(out, &m, GST_MAP_READ));
    for (i = 0; i < W * H; i++) conf_nonzero += (m.data[2 * i] | m.data[2 * i + 1]) != 0;
    gst_buffer_unmap(out, &m);
    assert_true(conf_nonzero > W * H / 2);
    gst_buffer_unref(out);
    gst_harness_teardown(hc);
    gst_harness_teardown(hi);
    gst_harness_teardown(h);
}

/* RGB in: depth from green, like the CLI; the image pad is RGB. */
static void test_rgb(void **state)
{
    static lib_out want;
    static uint8_t rgb[W * H * 3];
    dhpsf_pixfmt_image img = {DHPSF_PIX_RGB24, W, H, rgb, 3 * W, 3 * W * H};
    GstHarness *h = new_harness("video/x-raw,format=RGB,width=256,height=160,framerate=30/1", "depth");
    GstHarness *hi = gst_harness_new_with_element(h->element, NULL, "image");
    GstBuffer *out;
    int i;
    (void)state;
    for (i = 0; i < W * H * 3; i++) rgb[i] = frame8[i / 3];
    library_outputs(&img, 3, 0, &want);
    /* 3*256 = 768 bytes a row: GStreamer's RGB stride, no meta needed */
    assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_RGB, 3, 3 * W, 0)), GST_FLOW_OK);
    out = gst_harness_pull(h);
    check_samples_u16(out, want.depth);
    gst_buffer_unref(out);
    assert_caps(hi->sinkpad, "RGB");
    out = gst_harness_pull(hi);
    assert_int_equal(gst_buffer_get_size(out), (size_t)W * H * 3);
    gst_buffer_unref(out);
    gst_harness_teardown(hi);
    gst_harness_teardown(h);
}

/* A raw Bayer mosaic goes through the core's demosaic; image caps RGB. */
static void test_bayer(void **state)
{
    static lib_out want;
    dhpsf_pixfmt_image img = {DHPSF_PIX_SRGGB8, W, H, frame8, W, W * H};
    GstHarness *h = new_harness("video/x-bayer,format=rggb,width=256,height=160,framerate=30/1", "depth");
    GstHarness *hi = gst_harness_new_with_element(h->element, NULL, "image");
    GstBuffer *out;
    (void)state;
    library_outputs(&img, 3, 0, &want);
    assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_GRAY8, 1, W, 0)), GST_FLOW_OK);
    out = gst_harness_pull(h);
    check_samples_u16(out, want.depth);
    gst_buffer_unref(out);
    assert_caps(hi->sinkpad, "RGB");
    gst_buffer_unref(gst_harness_pull(hi));
    gst_harness_teardown(hi);
    gst_harness_teardown(h);
}

/* depth-unit=1mm: the codes are millimetres (ROS 16UC1). */
static void test_depth_unit_mm(void **state)
{
    static float depth[W * H];
    static uint16_t mm[W * H];
    static lib_out want;
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, W, H, frame8, W, W * H};
    GstHarness *h = new_harness(CAPS_GRAY8, "depth");
    GstBuffer *out;
    int i;
    (void)state;
    library_outputs(&img, 1, 1, &want);
    /* from the 0.1 mm codes back to mm, then rounded: within 1 of mm codes */
    for (i = 0; i < W * H; i++) depth[i] = want.depth[i] ? (float)want.depth[i] / 10.0f : NAN;
    dhpsf_depth_to_u16(depth, (size_t)W * H, 1.0f, mm);
    gst_harness_set(h, "dhpsfdepth", "depth-unit", GST_DHPSF_DEPTH_UNIT_MM, NULL);
    assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_GRAY8, 1, W, 0)), GST_FLOW_OK);
    out = gst_harness_pull(h);
    {
        GstMapInfo m;
        int bad = 0;
        assert_true(gst_buffer_map(out, &m, GST_MAP_READ));
        for (i = 0; i < W * H; i++) {
            int v = m.data[2 * i] | (m.data[2 * i + 1] << 8);
            if ((v == 0) != (mm[i] == 0) || abs(v - mm[i]) > 1) bad++;
            if (v && (v < 950 || v > 1050)) bad++;
        }
        gst_buffer_unmap(out, &m);
        assert_int_equal(bad, 0);
    }
    gst_buffer_unref(out);
    gst_harness_teardown(h);
}

/* threads: 1 (the streaming thread alone) and 3 workers give the library's
 * depth and restored image, bit for bit; the context has that many workers. */
static void test_threads(void **state)
{
    static lib_out want;
    dhpsf_pixfmt_image img = {DHPSF_PIX_GREY, W, H, frame8, W, W * H};
    const int counts[] = {1, 3};
    size_t k;
    (void)state;
    library_outputs(&img, 1, 0, &want);
    for (k = 0; k < sizeof counts / sizeof *counts; k++) {
        GstElement *e = gst_element_factory_make("dhpsfdepth", NULL);
        GstHarness *h, *hi;
        GstBuffer *out;
        GstMapInfo m;
        int i, diff = 0;
        g_object_set(e, "calibration", cal_text, "tile", TILE, "threads", counts[k], NULL);
        h = gst_harness_new_with_element(e, "sink", "depth");
        hi = gst_harness_new_with_element(e, NULL, "image");
        gst_object_unref(e);
        gst_harness_set_src_caps_str(h, CAPS_GRAY8);
        assert_int_equal(gst_harness_push(h, frame_buffer(GST_VIDEO_FORMAT_GRAY8, 1, W, 0)), GST_FLOW_OK);
        out = gst_harness_pull(h);
        check_samples_u16(out, want.depth);
        gst_buffer_unref(out);
        out = gst_harness_pull(hi);
        assert_true(gst_buffer_map(out, &m, GST_MAP_READ));
        for (i = 0; i < W * H; i++) {
            float r = want.restored[0][i];
            unsigned q = !(r > 0.0f) ? 0u : r >= 255.0f ? 255u : (unsigned)lrintf(r);
            diff += m.data[i] != q;
        }
        gst_buffer_unmap(out, &m);
        gst_buffer_unref(out);
        assert_int_equal(diff, 0);
        assert_int_equal(GST_DHPSF_DEPTH(h->element)->cfg_asked.workers, counts[k]);
        gst_harness_teardown(hi);
        gst_harness_teardown(h);
    }
}

/* The first error message on the element's bus, or NULL. */
static gchar *error_text(GstBus *bus)
{
    GstMessage *msg = gst_bus_pop_filtered(bus, GST_MESSAGE_ERROR);
    GError *err = NULL;
    gchar *text;
    if (!msg) return NULL;
    gst_message_parse_error(msg, &err, NULL);
    text = g_strdup(err->message);
    g_error_free(err);
    gst_message_unref(msg);
    return text;
}

static void expect_start_error(const char *calibration, const char *needle)
{
    GstElement *e = gst_element_factory_make("dhpsfdepth", NULL);
    GstBus *bus = gst_bus_new();
    gchar *text;
    assert_non_null(e);
    gst_element_set_bus(e, bus);
    if (calibration) g_object_set(e, "calibration", calibration, NULL);
    assert_int_equal(gst_element_set_state(e, GST_STATE_READY), GST_STATE_CHANGE_FAILURE);
    text = error_text(bus);
    assert_non_null(text);
    if (!strstr(text, needle)) print_message("error text: %s\n", text);
    assert_non_null(strstr(text, needle));
    g_free(text);
    gst_element_set_state(e, GST_STATE_NULL);
    gst_object_unref(e);
    gst_object_unref(bus);
}

static void test_bad_calibration(void **state)
{
    char path[] = "/tmp/dhpsf-gst-unit-XXXXXX";
    int fd = mkstemp(path);
    (void)state;
    assert_true(fd >= 0);
    assert_int_equal(write(fd, "dhpsf-calibration 1\nsigma_px banana\n", 36), 36);
    close(fd);
    expect_start_error(NULL, "No calibration");
    expect_start_error("/nonexistent/cal.txt", "Cannot read the calibration");
    expect_start_error(path, "Bad calibration");
    expect_start_error(path, ":2:"); /* the line */
    expect_start_error("dhpsf-calibration 1\nz 1 2 3\n", "Bad calibration");
    unlink(path);
}

/* A frame smaller than the tile: not negotiated, one error naming sizes. */
static void test_frame_smaller_than_tile(void **state)
{
    GstElement *e = gst_element_factory_make("dhpsfdepth", NULL);
    GstBus *bus = gst_bus_new();
    GstBuffer *b = gst_buffer_new_allocate(NULL, 48 * 40, NULL);
    GstHarness *h;
    gchar *text;
    (void)state;
    gst_element_set_bus(e, bus);
    g_object_set(e, "calibration", cal_text, "tile", TILE, NULL);
    h = gst_harness_new_with_element(e, "sink", "depth");
    gst_object_unref(e);
    gst_harness_set_src_caps_str(h, "video/x-raw,format=GRAY8,width=48,height=40,framerate=30/1");
    gst_buffer_memset(b, 0, 100, 48 * 40);
    assert_int_not_equal(gst_harness_push(h, b), GST_FLOW_OK);
    text = error_text(bus);
    assert_non_null(text);
    assert_non_null(strstr(text, "48x40 is smaller than the 64x64 tile"));
    g_free(text);
    b = gst_buffer_new_allocate(NULL, 48 * 40, NULL);
    assert_int_not_equal(gst_harness_push(h, b), GST_FLOW_OK);
    assert_null(error_text(bus)); /* once, not once per buffer */
    gst_element_set_bus(h->element, NULL);
    gst_object_unref(bus);
    gst_harness_teardown(h);
}

/* Caps queries: the sink accepts the documented formats and no other. */
static void test_caps_template(void **state)
{
    GstHarness *h = new_harness(CAPS_GRAY8, "depth");
    GstPad *sink = gst_element_get_static_pad(h->element, "sink");
    const char *yes[] = {CAPS_GRAY8, "video/x-raw,format=RGB,width=64,height=64,framerate=0/1",
                         "video/x-raw,format=GRAY16_LE,width=64,height=64,framerate=0/1",
                         "video/x-bayer,format=grbg,width=64,height=64,framerate=0/1"};
    const char *no[] = {"video/x-raw,format=I420,width=64,height=64,framerate=0/1",
                        "video/x-raw,format=RGBA,width=64,height=64,framerate=0/1"};
    size_t i;
    (void)state;
    for (i = 0; i < sizeof yes / sizeof *yes; i++) {
        GstCaps *c = gst_caps_from_string(yes[i]);
        assert_true(gst_pad_query_accept_caps(sink, c));
        gst_caps_unref(c);
    }
    for (i = 0; i < sizeof no / sizeof *no; i++) {
        GstCaps *c = gst_caps_from_string(no[i]);
        assert_false(gst_pad_query_accept_caps(sink, c));
        gst_caps_unref(c);
    }
    gst_object_unref(sink);
    gst_harness_teardown(h);
}

int main(int argc, char **argv)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gray8_depth_equals_library),
        cmocka_unit_test(test_image_not_linked),
        cmocka_unit_test(test_gray16_image_and_conf),
        cmocka_unit_test(test_rgb),
        cmocka_unit_test(test_bayer),
        cmocka_unit_test(test_depth_unit_mm),
        cmocka_unit_test(test_threads),
        cmocka_unit_test(test_bad_calibration),
        cmocka_unit_test(test_frame_smaller_than_tile),
        cmocka_unit_test(test_caps_template),
    };
    static float scene[W * H];
    int i;
    gst_init(&argc, &argv);
    assert_true(gst_element_register(NULL, "dhpsfdepth", GST_RANK_NONE, GST_TYPE_DHPSF_DEPTH));
    make_calibration();
    make_scene(scene);
    for (i = 0; i < W * H; i++) frame8[i] = (uint8_t)(scene[i] + 0.5f);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
