/* A sink that writes rows into caller-owned full-frame buffers. */
#include <string.h>
#include "dhpsf/dhpsf.h"

static void fb_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    dhpsf_framebuf *fb = (dhpsf_framebuf *)user;
    float *dst = NULL;
    size_t stride = 0;
    if (y < 0 || y >= fb->height || width > fb->width) { fb->overflow = 1; return; }
    if (kind == DHPSF_ROW_DEPTH) { dst = fb->depth_mm; stride = fb->depth_stride; }
    else if (kind == DHPSF_ROW_CONF) { dst = fb->conf; stride = fb->conf_stride; }
    else if (kind == DHPSF_ROW_SIGMA) { dst = fb->sigma_mm; stride = fb->sigma_stride; }
    else if (kind == DHPSF_ROW_RESTORED && plane >= 0 && plane < 3) { dst = fb->restored[plane]; stride = fb->restored_stride; }
    if (!dst) return;
    memcpy(dst + (size_t)y * stride, data, sizeof(float) * (size_t)width);
}

static void fb_tiles(void *user, int grid_row, const dhpsf_tile *tiles, int cols)
{
    dhpsf_framebuf *fb = (dhpsf_framebuf *)user;
    if (!fb->tiles) return;
    if (grid_row >= fb->tiles_rows || cols > fb->tiles_cols) { fb->overflow = 1; return; }
    memcpy(fb->tiles + (size_t)grid_row * fb->tiles_cols, tiles, sizeof(dhpsf_tile) * (size_t)cols);
}

void dhpsf_framebuf_sink(dhpsf_framebuf *fb, dhpsf_sink *sink)
{
    sink->user = fb;
    sink->row = fb_row;
    sink->tiles = fb_tiles;
}
