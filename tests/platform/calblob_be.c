/* The blob on a big-endian host (tests/platform/test_calblob_be.sh runs it on s390x
 * under qemu-user, and natively as a control): a blob written on a
 * little-endian machine must load bit-identically to the text, the
 * zero-copy view must refuse with DHPSF_ERR_FORMAT (on little-endian: work),
 * and the blob this host writes must be the same bytes.
 *
 *   calblob_be CAL.txt CAL.bin     exit 0 = all as expected */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dhpsf/calib_blob.h"

static int bad;
#define EXPECT(c, msg)                                  \
    do {                                                \
        if (!(c)) {                                     \
            fprintf(stderr, "calblob_be: %s\n", msg);   \
            bad = 1;                                    \
        }                                               \
    } while (0)

static unsigned char *read_all(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    unsigned char *b;
    long n;
    if (!f || fseek(f, 0, SEEK_END) || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET)) exit(2);
    b = (unsigned char *)malloc((size_t)n + 1);
    if (!b || fread(b, 1, (size_t)n, f) != (size_t)n) exit(2);
    fclose(f);
    *len = (size_t)n;
    return b;
}

static int same_arr(const float *a, const float *b, int n)
{
    return (a == NULL) == (b == NULL) && (a == NULL || memcmp(a, b, (size_t)n * sizeof *a) == 0);
}

static int same_calib(const dhpsf_calib *a, const dhpsf_calib *b)
{
    int c, ok = a->n == b->n && a->channels == b->channels && a->tile == b->tile && a->q == b->q &&
                same_arr(a->z_mm, b->z_mm, a->n) && same_arr(a->theta_deg, b->theta_deg, a->n) &&
                same_arr(a->p_px, b->p_px, a->n) && same_arr(&a->sigma_px, &b->sigma_px, 1) &&
                same_arr(&a->theta_min_deg, &b->theta_min_deg, 1) && same_arr(&a->theta_max_deg, &b->theta_max_deg, 1) &&
                same_arr(&a->p_min_px, &b->p_min_px, 1) && same_arr(&a->p_max_px, &b->p_max_px, 1) &&
                same_arr(&a->annulus_lo_px, &b->annulus_lo_px, 1) && same_arr(&a->annulus_hi_px, &b->annulus_hi_px, 1) &&
                same_arr(&a->smooth_px, &b->smooth_px, 1) && same_arr(&a->wiener_snr, &b->wiener_snr, 1) &&
                same_arr(&a->conf_min, &b->conf_min, 1);
    for (c = 0; c < 3; c++)
        ok = ok && same_arr(a->theta_ch[c], b->theta_ch[c], a->n) && same_arr(a->p_ch[c], b->p_ch[c], a->n);
    return ok;
}

int main(int argc, char **argv)
{
    static dhpsf_calib_buf text, loaded, odd;
    const unsigned one = 1;
    int big = *(const unsigned char *)&one == 0, line;
    dhpsf_calib view;
    unsigned char *t, *b, *out, *shifted;
    size_t tl, bl, w = 0;
    dhpsf_err e;
    if (argc != 3) return 2;
    t = read_all(argv[1], &tl);
    b = read_all(argv[2], &bl);
    EXPECT(dhpsf_calib_blob_crc32("123456789", 9) == 0xCBF43926u, "CRC-32 check value");
    EXPECT(dhpsf_calib_parse((const char *)t, tl, &text, &line) == DHPSF_OK, "text does not parse");
    EXPECT(dhpsf_calib_blob_load(b, bl, &loaded) == DHPSF_OK, "blob does not load");
    EXPECT(same_calib(&text.cal, &loaded.cal), "loaded blob differs from the text");
    shifted = (unsigned char *)malloc(bl + 1);
    memcpy(shifted + 1, b, bl);
    EXPECT(dhpsf_calib_blob_load(shifted + 1, bl, &odd) == DHPSF_OK && same_calib(&text.cal, &odd.cal),
           "load at an odd address");
    e = dhpsf_calib_blob_view(b, bl, &view);
    if (big)
        EXPECT(e == DHPSF_ERR_FORMAT, "the view must refuse a big-endian host");
    else
        EXPECT(e == DHPSF_OK && same_calib(&text.cal, &view), "the view on a little-endian host");
    out = (unsigned char *)malloc(bl);
    EXPECT(dhpsf_calib_blob_write(&text.cal, out, bl, &w) == DHPSF_OK && w == bl && memcmp(out, b, bl) == 0,
           "the blob written here differs from the little-endian one");
    b[bl / 2] ^= 4;
    EXPECT(dhpsf_calib_blob_load(b, bl, &loaded) == DHPSF_CALIB_BLOB_ERR_CRC, "a flipped bit must fail the CRC");
    b[bl / 2] ^= 4;
    EXPECT(dhpsf_calib_blob_load(b, bl - 1, &loaded) == DHPSF_ERR_CAL_TRUNCATED, "truncation");
    if (bad) return 1;
    printf("calblob_be: %s host: load bit-identical to the text, view %s, written blob identical\n",
           big ? "big-endian" : "little-endian", big ? "refused (unsupported format)" : "identical");
    free(t); free(b); free(out); free(shifted);
    return 0;
}
