/* dhpsf-frames --frames N: processes N frames of make bench's workload
 * (tools/bench/dhpsf-bench.c --frames: 1024×1024 uniform noise from the same
 * generator, one plane, depth + restoration, M = 256, q = 4, one worker, the
 * same two-sample calibration) through the public API only, and prints the
 * tile counts. Built for targets that have no FFTW (the benchmark links it):
 * make bench-aarch64 counts its instructions under qemu (mk/cross.mk). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dhpsf/dhpsf.h"
#include "../bench/workload.h"

int main(int argc, char **argv)
{
    dhpsf_calib cal;
    dhpsf_config cfg;
    dhpsf_band b;
    dhpsf_grid g;
    dhpsf_ctx *ctx = NULL;
    uint8_t *img = malloc((size_t)W * H * 3);
    void *ws = NULL;
    size_t bytes;
    int i, frames = 1;
    if (argc == 3 && strcmp(argv[1], "--frames") == 0) frames = atoi(argv[2]);
    else if (argc != 1) { fprintf(stderr, "usage: dhpsf-frames [--frames N]\n"); return 2; }
    if (!img) return 1;
    bench_workload(&cal, img);
    memset(&b, 0, sizeof b);
    b.width = W; b.rows = H; b.planes = 1; b.type = DHPSF_SAMPLE_U8;
    b.plane[0] = img; b.pixel_stride = 1; b.row_stride = W;
    memset(&cfg, 0, sizeof cfg);
    cfg.width = W; cfg.planes = 1; cfg.depth_only = 0;
    cfg.tile_w = cfg.tile_h = TILE; cfg.q = 4; cfg.workers = 1;
    bytes = dhpsf_workspace_size(&cfg, &cal);
    if (bytes == 0 || posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, bytes) != 0) return 1;
    if (dhpsf_init(ws, bytes, &cfg, &cal, &ctx) != DHPSF_OK) { fprintf(stderr, "dhpsf-frames: init failed\n"); return 1; }
    dhpsf_grid_for(ctx, H, &g);
    for (i = 0; i < frames; i++)
        if (dhpsf_process_frame(ctx, &b, NULL) != DHPSF_OK) { fprintf(stderr, "dhpsf-frames: process failed\n"); return 1; }
    printf("tiles %d restore_tiles %d arithmetic %s\n", g.cols * g.rows, g.restore_cols * g.restore_rows,
           dhpsf_arithmetic());
    free(ws);
    free(img);
    return 0;
}
