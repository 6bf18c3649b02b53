/* A minimal firmware that links the fixed-point core the way a vendor
 * would: calibration as const arrays, a static workspace, rows pushed as a
 * sensor delivers them, results through a sink. Built for Cortex-M with
 * -mfloat-abi=soft by `make check-nofloat` / `make cross`, never run: its
 * linked image must contain no floating-point helper (__aeabi_f*, __aeabi_d*). */
#include <stdint.h>
#include "dhpsf/dhpsf.h"

#define W 256
#define H 256

static const float z_mm[3] = { 960.0f, 1010.0f, 1060.0f };
static const float theta[3] = { 5.0f, 90.0f, 175.0f };
static const float p_px[3] = { 6.5f, 7.0f, 7.5f };
static uint8_t frame[H][W];
static uint64_t workspace[(1u << 20) / 8];
static volatile int32_t sink_sum;

static void on_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    const uint32_t *bits = (const uint32_t *)(const void *)data;   /* no float arithmetic here */
    (void)user; (void)kind; (void)plane; (void)y;
    sink_sum += (int32_t)bits[width / 2];
}

int main(void)
{
    dhpsf_calib cal = { 0 };
    dhpsf_config cfg = { 0 };
    dhpsf_sink sink = { 0, on_row, 0 };
    dhpsf_band band = { 0 };
    dhpsf_ctx *ctx;
    size_t need;
    int y;
    cal.n = 3; cal.z_mm = z_mm; cal.theta_deg = theta; cal.p_px = p_px;
    cal.sigma_px = 1.3f; cal.theta_min_deg = 5.0f; cal.theta_max_deg = 175.0f;
    cal.p_min_px = 6.5f; cal.p_max_px = 7.5f;
    cfg.width = W; cfg.tile_w = cfg.tile_h = 128;
    need = dhpsf_workspace_size(&cfg, &cal);
    if (need > sizeof workspace || dhpsf_init(workspace, sizeof workspace, &cfg, &cal, &ctx) != DHPSF_OK) return 1;
    for (y = 0; y < H; y++) {
        int x;
        for (x = 0; x < W; x++) frame[y][x] = (uint8_t)((x * 7 + y * 13) ^ (x * y));
    }
    if (dhpsf_frame_begin(ctx, H, &sink) != DHPSF_OK) return 2;
    band.width = W; band.rows = 16; band.planes = 1; band.type = DHPSF_SAMPLE_U8;
    band.pixel_stride = 1; band.row_stride = W;
    for (y = 0; y < H; y += 16) {
        band.plane[0] = frame[y];
        if (dhpsf_push_rows(ctx, &band) != DHPSF_OK) return 3;
    }
    return dhpsf_frame_end(ctx) == DHPSF_OK ? 0 : 4;
}
