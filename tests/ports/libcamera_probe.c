/* libcamera_probe: the libcamera backend from a plain C program, for the
 * shell tests (and as the smallest example of using it from C).
 *
 *   libcamera_probe --list
 *   libcamera_probe [--camera ID] [--format F[,F...]] [--size WxH] [--frames N]
 *
 * --list prints the camera ids, one per line (nothing when there is none)
 * and exits 0. Otherwise opens the camera through dhpsf_capture_open, prints
 * what it gave on stdout, captures N frames (default 0: none) and closes.
 * Failures: one line "libcamera_probe: ..." on stderr, exit 1. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/capture.h"
#include "dhpsf/pixfmt.h"
#include "libcamera/dhpsf_libcamera.h"

#define PROG "libcamera_probe"

int main(int argc, char **argv)
{
    const char *camera = NULL;
    uint32_t formats[16];
    int n_formats = 0, i;
    long frames = 0;
    dhpsf_capture_config cfg;
    dhpsf_capture *cap = NULL;
    const dhpsf_capture_info *info;
    char err[512];
    dhpsf_err e;
    memset(&cfg, 0, sizeof cfg);
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--list") == 0) {
            static char ids[8192];
            int n = dhpsf_libcamera_list(ids, sizeof ids, err, sizeof err);
            if (n < 0) {
                fprintf(stderr, PROG ": %s\n", err);
                return 1;
            }
            fputs(ids, stdout);
            return 0;
        } else if (strcmp(a, "--camera") == 0 && v) {
            camera = v;
            i++;
        } else if (strcmp(a, "--frames") == 0 && v) {
            frames = strtol(v, NULL, 10);
            i++;
        } else if (strcmp(a, "--size") == 0 && v && sscanf(v, "%dx%d", &cfg.width, &cfg.height) == 2) {
            i++;
        } else if (strcmp(a, "--format") == 0 && v) {
            char buf[256], *tok, *save = NULL;
            snprintf(buf, sizeof buf, "%s", v);
            for (tok = strtok_r(buf, ",", &save); tok && n_formats < 16; tok = strtok_r(NULL, ",", &save))
                formats[n_formats++] = dhpsf_pixfmt_fourcc_from_name(tok);
            cfg.formats = formats;
            cfg.n_formats = n_formats;
            i++;
        } else {
            fprintf(stderr, "usage: " PROG " --list | [--camera ID] [--format F,...] [--size WxH] [--frames N]\n");
            return 2;
        }
    }
    e = dhpsf_capture_open(&cap, DHPSF_CAPTURE_LIBCAMERA, camera, &cfg, err, sizeof err);
    if (e == DHPSF_ERR_ARG && strstr(err, "not built in"))
        /* ports/capture/capture.c without the libcamera dispatch: the backend directly */
        e = dhpsf_libcamera_open(&cap, camera, &cfg, err, sizeof err);
    if (e != DHPSF_OK) {
        fprintf(stderr, PROG ": %s\n", err);
        return 1;
    }
    info = dhpsf_capture_get_info(cap);
    printf("driver %s\ncard %s\nid %s\nformat %s\nsize %dx%d\nstride %zu\nplanes %d\nbuffers %d\n", info->driver,
           info->card, info->bus, dhpsf_pixfmt_find(info->fourcc) ? dhpsf_pixfmt_find(info->fourcc)->name : "?",
           info->width, info->height, info->stride[0], info->mem_planes, info->buffers);
    if (frames > 0) {
        long k;
        e = dhpsf_capture_start(cap);
        for (k = 0; e == DHPSF_OK && k < frames; k++) {
            dhpsf_capture_frame f;
            int r = dhpsf_capture_next(cap, &f, 5000);
            if (r != DHPSF_OK) {
                fprintf(stderr, PROG ": %s\n", dhpsf_capture_error(cap));
                dhpsf_capture_close(cap);
                return 1;
            }
            printf("frame %u bytes %zu\n", (unsigned)f.sequence, f.plane[0].bytesused);
            e = dhpsf_capture_release(cap, &f);
        }
        if (e != DHPSF_OK) {
            fprintf(stderr, PROG ": %s\n", dhpsf_capture_error(cap));
            dhpsf_capture_close(cap);
            return 1;
        }
    }
    dhpsf_capture_close(cap);
    return 0;
}
