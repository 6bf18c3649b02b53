/*
 * cross-probe: what `make cross` runs on the target's own code. Prints the
 * workspace dhpsf_workspace_size() asks for at M = 128 and 256 for a few
 * frame widths, then runs one small frame through the streaming pipeline
 * (which keeps every processing function in the linked image, so the
 * image's code size is what a firmware streaming frames pays).
 *
 * Built for bare metal (arm-none-eabi, no semihosting), it has its own
 * _start and talks to the outside through two Linux EABI system calls, so
 * that qemu-arm (user mode) can execute it: the numbers then come from the
 * target's compiler, ABI and struct layout (32-bit pointers and size_t,
 * AAPCS alignment, short enums), not from the host. Built for a hosted
 * system it is an ordinary program.
 */
#include <stddef.h>
#include <stdint.h>
#include "dhpsf/dhpsf.h"

#if defined(__arm__) && !defined(__linux__)
#define PROBE_BARE 1
static long probe_sys(long n, long a, long b, long c)
{
    register long r0 __asm__("r0") = a;
    register long r1 __asm__("r1") = b;
    register long r2 __asm__("r2") = c;
    register long r7 __asm__("r7") = n;
    __asm__ volatile("svc 0" : "+r"(r0) : "r"(r1), "r"(r2), "r"(r7) : "memory");
    return r0;
}
static void out(const char *s)
{
    size_t n = 0;
    while (s[n]) n++;
    (void)probe_sys(4 /* write */, 1, (long)s, (long)n);
}
#else
#include <stdio.h>
static void out(const char *s) { fputs(s, stdout); }
#endif

static void out_u(unsigned long v)
{
    char b[24];
    int i = 23;
    b[i] = '\0';
    do { b[--i] = (char)('0' + v % 10); v /= 10; } while (v && i > 0);
    out(b + i);
}

/* The project's standard test camera (tests/support/testutil.c): z 950..1050 mm,
 * θ 5..175°, p 6.5..7.5 px, σ 1.3 px, 21 samples. The workspace depends on
 * it only through the annulus and the smoothing width. Constant tables, so
 * that the probe itself does no floating point: in the fixed build every
 * soft-float helper in the image is the library's. */
static const float cz[21] = {950, 955, 960, 965, 970, 975, 980, 985, 990, 995, 1000,
                             1005, 1010, 1015, 1020, 1025, 1030, 1035, 1040, 1045, 1050};
static const float cth[21] = {5.0f, 13.5f, 22.0f, 30.5f, 39.0f, 47.5f, 56.0f, 64.5f, 73.0f, 81.5f, 90.0f,
                              98.5f, 107.0f, 115.5f, 124.0f, 132.5f, 141.0f, 149.5f, 158.0f, 166.5f, 175.0f};
static const float cp[21] = {6.5f, 6.55f, 6.6f, 6.65f, 6.7f, 6.75f, 6.8f, 6.85f, 6.9f, 6.95f, 7.0f,
                             7.05f, 7.1f, 7.15f, 7.2f, 7.25f, 7.3f, 7.35f, 7.4f, 7.45f, 7.5f};
static void make_calib(dhpsf_calib *cal)
{
    cal->n = 21; cal->z_mm = cz; cal->theta_deg = cth; cal->p_px = cp;
    cal->sigma_px = 1.3f;
    cal->theta_min_deg = 5.0f; cal->theta_max_deg = 175.0f;
    cal->p_min_px = 6.5f; cal->p_max_px = 7.5f;
}

static size_t ws_for(const dhpsf_calib *cal, int m, int width, int planes, int depth_only)
{
    dhpsf_config cfg = {0};
    cfg.width = width; cfg.planes = planes; cfg.depth_only = depth_only;
    cfg.tile_w = cfg.tile_h = m; cfg.q = 4;
    return dhpsf_workspace_size(&cfg, cal);
}

/* One 128×128 frame, M = 64, one plane, restored, through the streaming
 * API a firmware uses; the workspace is static. */
#define RUN_W 128
#define RUN_H 128
static unsigned char frame[RUN_W * RUN_H];
#ifdef __GNUC__
static uint64_t workspace[(256 * 1024) / 8] __attribute__((aligned(DHPSF_WORKSPACE_ALIGN)));
#else
static uint64_t workspace[(256 * 1024) / 8];
#endif
static int valid_tiles, tiles_seen, rows_seen;

static void on_tiles(void *user, int grid_row, const dhpsf_tile *t, int cols)
{
    int j;
    (void)user; (void)grid_row;
    for (j = 0; j < cols; j++) { tiles_seen++; valid_tiles += t[j].valid != 0; }
}
static void on_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *d, int w)
{
    (void)user; (void)plane; (void)y; (void)d; (void)w;
    rows_seen += kind == DHPSF_ROW_RESTORED;
}

static int run_frame(const dhpsf_calib *cal)
{
    dhpsf_config cfg = {0};
    dhpsf_ctx *ctx = NULL;
    dhpsf_sink sink = {0};
    dhpsf_band band = {0};
    uint32_t s = 12345u;
    size_t need;
    int i, e;
    for (i = 0; i < RUN_W * RUN_H; i++) {   /* white noise: a texture, not a scene */
        s = s * 1664525u + 1013904223u;
        frame[i] = (unsigned char)(s >> 24);
    }
    cfg.width = RUN_W; cfg.tile_w = cfg.tile_h = 64; cfg.q = 4;
    need = dhpsf_workspace_size(&cfg, cal);
    out("run: 128x128 u8 frame, M = 64, q = 4, restored: workspace ");
    out_u((unsigned long)need);
    out(" bytes\n");
    if (need == 0 || need > sizeof workspace) return 1;
    e = dhpsf_init(workspace, sizeof workspace, &cfg, cal, &ctx);
    if (e) { out("run: dhpsf_init: "); out(dhpsf_strerror(e)); out("\n"); return 1; }
    sink.row = on_row; sink.tiles = on_tiles;
    band.width = RUN_W; band.rows = RUN_H; band.planes = 1; band.type = DHPSF_SAMPLE_U8;
    band.plane[0] = frame; band.pixel_stride = 1; band.row_stride = RUN_W;
    e = dhpsf_process_frame(ctx, &band, &sink);
    if (e) { out("run: process_frame: "); out(dhpsf_strerror(e)); out("\n"); return 1; }
    out("run: ");
    out_u((unsigned long)tiles_seen);
    out(" depth tiles, ");
    out_u((unsigned long)rows_seen);
    out(" restored rows, arithmetic ");
    out(dhpsf_arithmetic());
    out("\n");
    return tiles_seen == 25 && rows_seen == RUN_H ? 0 : 1;
}

static int probe(void)
{
    static const int ms[2] = {128, 256};
    static const int widths[3] = {0, 640, 1280};   /* 0: one tile wide */
    dhpsf_calib cal = {0};
    int i, k;
    make_calib(&cal);
    out("target: sizeof(void *) = ");
    out_u((unsigned long)sizeof(void *));
    out(", sizeof(size_t) = ");
    out_u((unsigned long)sizeof(size_t));
    out(", arithmetic ");
    out(dhpsf_arithmetic());
    out("\n");
    for (i = 0; i < 2; i++)
        for (k = 0; k < 3; k++) {
            int m = ms[i], w = widths[k] ? widths[k] : m;
            out("workspace M=");
            out_u((unsigned long)m);
            out(" width=");
            out_u((unsigned long)w);
            out(": depth-only ");
            out_u((unsigned long)ws_for(&cal, m, w, 1, 1));
            out(", depth+restore grey ");
            out_u((unsigned long)ws_for(&cal, m, w, 1, 0));
            out(", depth+restore RGB ");
            out_u((unsigned long)ws_for(&cal, m, w, 3, 0));
            out(" bytes\n");
        }
    return run_frame(&cal);
}

#ifdef PROBE_BARE
void _start(void) __attribute__((noreturn));
void _start(void)
{
    int rc = probe();
    for (;;) (void)probe_sys(1 /* exit */, rc, 0, 0);
}
#else
int main(void) { return probe(); }
#endif
