/* A minimal firmware on the fixed-point core, the way a vendor links it:
 * the calibration as a C header made by dhpsf-caltool (const tables in
 * flash, no parser), a static workspace, rows pushed in bands as a sensor
 * delivers them, and every result through the integer interface
 * (dhpsf_process_frame_int's sink: depth in 0.1 mm, confidence Q8.8,
 * restored samples in the input's units). No float is read or written at
 * run time, and the linked image holds no floating-point helper
 * (make check-nofloat, for Cortex-M4 with -mfloat-abi=soft).
 *
 * The frame is rendered here, in integers, as the double-helix camera
 * would see a textured plane at one depth: two copies of a blurred texture
 * shifted by ±(5, 5) px, i.e. a lobe pair at θ = 45°, p = 7.07 px, which
 * camera.cal puts at z = 960 + 50·40/85 = 983.5 mm. main() returns 0 when
 * the depth comes out there (±1 mm) on most of the frame and the restored
 * image is closer to the sharp texture than the coded frame is.
 * Built with -DFW_HOST it also prints what it measured (tests/platform/
 * test_firmware.sh runs it on the host). */
#include <stdint.h>
#include <string.h>
#include "dhpsf/dhpsf.h"
#include "fw_calib.h"   /* dhpsf-caltool convert camera.cal fw_calib.h */
#ifdef FW_HOST
#include <stdio.h>
#endif

#define W 256
#define H 256
#define BAND 16
#define DX 5
#define DY 5
#define Z_EXPECT_DMM 9835   /* 983.5 mm */
#define Z_TOL_DMM 10

/* what dhpsf_workspace_size asks for here fits 1 MiB on the firmware's
 * target (0.93 MiB); the host build's vector transforms (src/fft.h: NEON,
 * SSE4.1/AVX2) add their plan's work area, 88 KiB at M = 128 */
#ifdef FW_HOST
static uint64_t workspace[((1u << 20) + (128u << 10)) / 8];
#else
static uint64_t workspace[(1u << 20) / 8];
#endif
static uint8_t band_rows[BAND][W];

/* The scene's texture: white noise from a hash of the position (periodic in
 * W×H, so shifted copies wrap instead of leaving the frame). */
static int texture(int x, int y)
{
    uint32_t h = (uint32_t)(((x % W) + W) % W) * 0x9e3779b1u ^ (uint32_t)(((y % H) + H) % H) * 0x85ebca77u;
    h ^= h >> 15; h *= 0x2c1b3c6du; h ^= h >> 12; h *= 0x297a2d39u; h ^= h >> 15;
    return (int)(h & 0xffu);
}

/* One lobe: the texture through a 1-2-1 × 1-2-1 blur, ×16. */
static int lobe(int x, int y)
{
    static const int k[3] = { 1, 2, 1 };
    int i, j, s = 0;
    for (j = -1; j <= 1; j++)
        for (i = -1; i <= 1; i++) s += k[i + 1] * k[j + 1] * texture(x + i, y + j);
    return s;
}

/* the coded frame: (lobe at -d + lobe at +d) / 2, rounded, in 0..255 */
static uint8_t coded(int x, int y) { return (uint8_t)((lobe(x - DX, y - DY) + lobe(x + DX, y + DY) + 16) / 32); }

/* the sharp image of the plane: one lobe, centred */
static int sharp(int x, int y) { return (lobe(x, y) + 8) / 16; }

typedef struct {
    int32_t depth_rows, valid_px, near_px, tiles, valid_tiles, z_centre_dmm;
    int64_t err_restored, err_coded;   /* Σ|·| against the sharp image, central region */
    int32_t restored_rows;
} fw_result;

static volatile fw_result result;   /* volatile: the image keeps it, a debugger reads it */

static void on_depth(void *user, int y, const uint16_t *z_dmm, const uint16_t *conf_q8, int width)
{
    fw_result *r = (fw_result *)user;
    int x;
    (void)conf_q8;
    r->depth_rows++;
    for (x = 0; x < width; x++) {
        if (z_dmm[x] == DHPSF_DEPTH_INVALID) continue;
        r->valid_px++;
        if (z_dmm[x] >= Z_EXPECT_DMM - Z_TOL_DMM && z_dmm[x] <= Z_EXPECT_DMM + Z_TOL_DMM) r->near_px++;
    }
    if (y == H / 2) r->z_centre_dmm = z_dmm[W / 2];
}

static void on_restored(void *user, int plane, int y, const int32_t *v, int width)
{
    fw_result *r = (fw_result *)user;
    int x;
    (void)plane;
    r->restored_rows++;
    if (y < H / 4 || y >= 3 * H / 4) return;
    for (x = width / 4; x < 3 * width / 4; x++) {
        int32_t s = sharp(x, y), c = coded(x, y);
        r->err_restored += v[x] > s ? v[x] - s : s - v[x];
        r->err_coded += c > s ? c - s : s - c;
    }
}

static void on_tiles(void *user, int grid_row, const dhpsf_tile_int *t, int cols)
{
    fw_result *r = (fw_result *)user;
    int j;
    (void)grid_row;
    for (j = 0; j < cols; j++) {
        r->tiles++;
        if (t[j].valid) r->valid_tiles++;
    }
}

int main(void)
{
    dhpsf_config cfg;
    dhpsf_sink_int sink;
    dhpsf_band band;
    dhpsf_ctx *ctx;
    fw_result r;
    int y0, y, x;
    memset(&cfg, 0, sizeof cfg);
    memset(&band, 0, sizeof band);
    memset(&sink, 0, sizeof sink);
    memset(&r, 0, sizeof r);
    cfg.width = W;
    cfg.tile_w = cfg.tile_h = 128;
    if (dhpsf_workspace_size(&cfg, &fw_calib) > sizeof workspace) return 1;
    if (dhpsf_init(workspace, sizeof workspace, &cfg, &fw_calib, &ctx) != DHPSF_OK) return 2;
    sink.user = &r;
    sink.depth = on_depth;
    sink.restored = on_restored;
    sink.tiles = on_tiles;
    if (dhpsf_frame_begin_int(ctx, H, &sink) != DHPSF_OK) return 3;
    band.width = W; band.rows = BAND; band.planes = 1; band.type = DHPSF_SAMPLE_U8;
    band.pixel_stride = 1; band.row_stride = W;
    band.plane[0] = band_rows;
    for (y0 = 0; y0 < H; y0 += BAND) {
        for (y = 0; y < BAND; y++)
            for (x = 0; x < W; x++) band_rows[y][x] = coded(x, y0 + y);
        if (dhpsf_push_rows(ctx, &band) != DHPSF_OK) return 4;
    }
    if (dhpsf_frame_end(ctx) != DHPSF_OK) return 5;
    memcpy((void *)&result, &r, sizeof r);
#ifdef FW_HOST
    printf("fw: %d depth rows, valid pixels %d of %d, within 1 mm of 983.5 mm: %d; centre %d.%d mm\n",
           (int)r.depth_rows, (int)r.valid_px, W * H, (int)r.near_px, (int)(r.z_centre_dmm / 10),
           (int)(r.z_centre_dmm % 10));
    printf("fw: tiles valid %d of %d; restored rows %d; mean |error| vs the sharp image x1000: restored %ld, coded %ld\n",
           (int)r.valid_tiles, (int)r.tiles, (int)r.restored_rows, (long)(r.err_restored * 1000 / (W / 2 * H / 2)),
           (long)(r.err_coded * 1000 / (W / 2 * H / 2)));
#endif
    if (r.depth_rows != H || r.restored_rows != H) return 6;
    if (r.valid_tiles * 10 < r.tiles * 8) return 7;                 /* >= 80 % of tiles valid */
    if (r.near_px * 10 < r.valid_px * 9 || r.valid_px * 10 < W * H * 8) return 8;
    if (r.z_centre_dmm < Z_EXPECT_DMM - Z_TOL_DMM || r.z_centre_dmm > Z_EXPECT_DMM + Z_TOL_DMM) return 9;
    if (!(r.err_restored < r.err_coded)) return 10;
    return 0;
}
