/* z16tool: reads a dhpsf-stream --z16 stream (docs/v4l2.md) for the tests.
 *
 *   z16tool FILE W H [--frames N] [--equal REF.pfm] [--close REF.pfm TOL_MM SHARE]
 *                    [--same FILE2] [--pfm K OUT.pfm]
 *
 * Prints "frames N". --frames: fails unless the file holds exactly N whole
 * frames. --equal: fails unless every frame is REF (depth in mm, NaN invalid)
 * coded as the stream codes it (round(10·z), 0 invalid, 1..65535). --close:
 * fails unless in every frame at least SHARE (0..1) of the pixels agree with
 * REF: both invalid, or both valid within TOL_MM. --same:
 * fails unless the frames of FILE2 are those of FILE, and as many.
 * --pfm: frame K (0-based) to a PFM in mm, NaN where the code is 0.
 * Exit 0 when every check holds, 1 otherwise (one line on stderr). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "imgio.h"

static int fail(const char *msg, const char *arg)
{
    fprintf(stderr, "z16tool: %s%s\n", msg, arg ? arg : "");
    return 1;
}

static unsigned char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    unsigned char *buf = NULL;
    size_t cap = 0, n = 0, r;
    if (!f) return NULL;
    do {
        if (n == cap) {
            unsigned char *nb = realloc(buf, cap ? 2 * cap : 1 << 20);
            if (!nb) {
                free(buf);
                fclose(f);
                return NULL;
            }
            buf = nb;
            cap = cap ? 2 * cap : 1 << 20;
        }
        r = fread(buf + n, 1, cap - n, f);
        n += r;
    } while (r > 0);
    fclose(f);
    *len = n;
    return buf ? buf : malloc(1);
}

static unsigned code_of(float z)
{
    double v;
    if (!(z > 0.0f) || !isfinite(z)) return 0;
    v = floor((double)z * 10.0 + 0.5);
    return v < 1.0 ? 1u : (v > 65535.0 ? 65535u : (unsigned)v);
}

int main(int argc, char **argv)
{
    const char *ref = NULL, *same = NULL, *out = NULL, *close_ref = NULL;
    double same_share = 1.0, same_tol = 0.0;
    double tol = 0.0, share = 1.0;
    long want = -1, k = -1, frames, f;
    unsigned char *data;
    size_t len, npix, fb, i;
    int w, h, a, rc = 0;
    char err[512];
    if (argc < 4) return fail("usage: z16tool FILE W H [--frames N] [--equal REF.pfm] [--same F2] [--pfm K OUT.pfm]", NULL);
    w = atoi(argv[2]);
    h = atoi(argv[3]);
    if (w < 1 || h < 1) return fail("bad size", NULL);
    for (a = 4; a < argc; a++) {
        if (strcmp(argv[a], "--frames") == 0 && a + 1 < argc) want = atol(argv[++a]);
        else if (strcmp(argv[a], "--equal") == 0 && a + 1 < argc) ref = argv[++a];
        else if (strcmp(argv[a], "--same") == 0 && a + 1 < argc) same = argv[++a];
        else if (strcmp(argv[a], "--same-share") == 0 && a + 2 < argc) {
            same_share = atof(argv[++a]);
            same_tol = atof(argv[++a]);
        }
        else if (strcmp(argv[a], "--close") == 0 && a + 3 < argc) {
            close_ref = argv[++a];
            tol = atof(argv[++a]);
            share = atof(argv[++a]);
        }
        else if (strcmp(argv[a], "--pfm") == 0 && a + 2 < argc) {
            k = atol(argv[++a]);
            out = argv[++a];
        } else
            return fail("unknown argument ", argv[a]);
    }
    data = slurp(argv[1], &len);
    if (!data) return fail("cannot read ", argv[1]);
    npix = (size_t)w * (size_t)h;
    fb = 2 * npix;
    if (len % fb) {
        fprintf(stderr, "z16tool: %s: %zu bytes is no whole number of %dx%d frames\n", argv[1], len, w, h);
        free(data);
        return 1;
    }
    frames = (long)(len / fb);
    printf("frames %ld\n", frames);
    if (want >= 0 && frames != want) {
        fprintf(stderr, "z16tool: %s: %ld frames, want %ld\n", argv[1], frames, want);
        rc = 1;
    }
    if (ref) {
        float *z;
        int rw, rh, rcn;
        long bad = 0;
        if (pfm_read(ref, &z, &rw, &rh, &rcn, err, sizeof err) != 0) {
            free(data);
            return fail(err, NULL);
        }
        if (rw != w || rh != h || rcn != 1) {
            free(z);
            free(data);
            return fail("reference size differs: ", ref);
        }
        for (f = 0; f < frames; f++)
            for (i = 0; i < npix; i++) {
                const unsigned char *p = data + (size_t)f * fb + 2 * i;
                if ((unsigned)(p[0] | p[1] << 8) != code_of(z[i])) bad++;
            }
        if (bad) {
            fprintf(stderr, "z16tool: %ld samples differ from %s\n", bad, ref);
            rc = 1;
        }
        free(z);
    }
    if (close_ref) {
        float *z;
        int rw, rh, rcn;
        if (pfm_read(close_ref, &z, &rw, &rh, &rcn, err, sizeof err) != 0) {
            free(data);
            return fail(err, NULL);
        }
        if (rw != w || rh != h || rcn != 1) {
            free(z);
            free(data);
            return fail("reference size differs: ", close_ref);
        }
        for (f = 0; f < frames; f++) {
            size_t agree = 0;
            for (i = 0; i < npix; i++) {
                const unsigned char *p = data + (size_t)f * fb + 2 * i;
                unsigned v = (unsigned)(p[0] | p[1] << 8), r = code_of(z[i]);
                if ((v == 0 && r == 0) || (v && r && fabs(0.1 * v - 0.1 * r) <= tol + 1e-9)) agree++;
            }
            printf("frame %ld agrees %.2f %%\n", f, 100.0 * agree / npix);
            if ((double)agree < share * (double)npix) {
                fprintf(stderr, "z16tool: frame %ld: %.2f %% agree with %s, want %.2f %%\n", f, 100.0 * agree / npix,
                        close_ref, 100.0 * share);
                rc = 1;
            }
        }
        free(z);
    }
    if (same) {
        size_t len2;
        unsigned char *d2 = slurp(same, &len2);
        if (!d2) rc = fail("cannot read ", same);
        else if (len2 != len) rc = fail("streams differ in length: ", same);
        else if (same_share >= 1.0 && memcmp(d2, data, len) != 0) rc = fail("streams differ: ", same);
        else if (same_share < 1.0) {
            /* --same-share S: at least S of the samples equal (both invalid, or
             * both valid within same_tol mm) */
            size_t n = len / 2, agree = 0;
            for (i = 0; i < n; i++) {
                unsigned a1 = (unsigned)(data[2 * i] | data[2 * i + 1] << 8), b1 = (unsigned)(d2[2 * i] | d2[2 * i + 1] << 8);
                if ((a1 == 0 && b1 == 0) || (a1 && b1 && fabs(0.1 * a1 - 0.1 * b1) <= same_tol + 1e-9)) agree++;
            }
            printf("agree %.3f %% with %s\n", 100.0 * agree / (double)n, same);
            if ((double)agree < same_share * (double)n) rc = fail("streams differ beyond --same-share: ", same);
        }
        free(d2);
    }
    if (out) {
        float *z;
        if (k < 0 || k >= frames) {
            free(data);
            return fail("no such frame for --pfm", NULL);
        }
        z = malloc(npix * sizeof *z);
        if (!z) {
            free(data);
            return fail("out of memory", NULL);
        }
        for (i = 0; i < npix; i++) {
            const unsigned char *p = data + (size_t)k * fb + 2 * i;
            unsigned v = (unsigned)(p[0] | p[1] << 8);
            z[i] = v ? 0.1f * (float)v : NAN;
        }
        if (pfm_write(out, z, w, h, 1, err, sizeof err) != 0) rc = fail(err, NULL);
        free(z);
    }
    free(data);
    return rc;
}
