/* Shared by the libFuzzer harnesses: bitwise comparison of two calibrations
 * and the text round trip. A property that fails calls abort(), which
 * libFuzzer reports as a crash with the input saved. */
#ifndef DHPSF_FUZZ_COMMON_H
#define DHPSF_FUZZ_COMMON_H
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "dhpsf/calib_blob.h"
#include "dhpsf/dhpsf.h"

/* The text form of a valid table reads back bit for bit (-0 included,
 * issue #20); FUZZ_STRICT_TEXT=0 (make fuzz FUZZ_DEFS=-DFUZZ_STRICT_TEXT=0)
 * compares it by value only, as before that fix. */
#ifndef FUZZ_STRICT_TEXT
#define FUZZ_STRICT_TEXT 1
#endif

static void fuzz_fail(const char *what)
{
    fprintf(stderr, "fuzz property violated: %s\n", what);
    abort();
}

static int fuzz_same_bits(const void *a, const void *b, size_t n) { return memcmp(a, b, n) == 0; }

/* lenient: +0.0 and -0.0 are equal */
static int fuzz_same_f(float a, float b, int lenient)
{
    if (lenient && a == 0.0f && b == 0.0f) return 1;
    return fuzz_same_bits(&a, &b, sizeof a);
}

static int fuzz_same_arr(const float *a, const float *b, int n, int lenient)
{
    int i;
    if ((a == NULL) != (b == NULL)) return 0;
    for (i = 0; a && i < n; i++)
        if (!fuzz_same_f(a[i], b[i], lenient)) return 0;
    return 1;
}

/* lenient: compare as the text format can express it. */
static void fuzz_assert_same(const dhpsf_calib *a, const dhpsf_calib *b, int lenient, const char *ctx)
{
    int c;
    char msg[160];
    float alo = a->annulus_lo_px, blo = b->annulus_lo_px;
#define CHECK(cond, field)                                                   \
    do {                                                                     \
        if (!(cond)) {                                                       \
            snprintf(msg, sizeof msg, "%s: field %s differs", ctx, field);   \
            fuzz_fail(msg);                                                  \
        }                                                                    \
    } while (0)
    if (lenient && !(a->annulus_hi_px > 0.0f)) alo = 0.0f;
    if (lenient && !(b->annulus_hi_px > 0.0f)) blo = 0.0f;
    CHECK(a->n == b->n, "n");
    CHECK(a->channels == b->channels, "channels");
    CHECK(a->tile == b->tile, "tile");
    CHECK(a->q == b->q, "q");
    CHECK(fuzz_same_arr(a->z_mm, b->z_mm, a->n, lenient), "z_mm");
    CHECK(fuzz_same_arr(a->theta_deg, b->theta_deg, a->n, lenient), "theta_deg");
    CHECK(fuzz_same_arr(a->p_px, b->p_px, a->n, lenient), "p_px");
    CHECK(fuzz_same_f(a->sigma_px, b->sigma_px, lenient), "sigma_px");
    CHECK(fuzz_same_f(a->theta_min_deg, b->theta_min_deg, lenient), "theta_min_deg");
    CHECK(fuzz_same_f(a->theta_max_deg, b->theta_max_deg, lenient), "theta_max_deg");
    CHECK(fuzz_same_f(a->p_min_px, b->p_min_px, lenient), "p_min_px");
    CHECK(fuzz_same_f(a->p_max_px, b->p_max_px, lenient), "p_max_px");
    CHECK(fuzz_same_f(alo, blo, lenient), "annulus_lo_px");
    CHECK(fuzz_same_f(a->annulus_hi_px, b->annulus_hi_px, lenient), "annulus_hi_px");
    CHECK(fuzz_same_f(a->smooth_px, b->smooth_px, lenient), "smooth_px");
    CHECK(fuzz_same_f(a->wiener_snr, b->wiener_snr, lenient), "wiener_snr");
    CHECK(fuzz_same_f(a->conf_min, b->conf_min, lenient), "conf_min");
    for (c = 0; c < 3; c++) {
        CHECK(fuzz_same_arr(a->theta_ch[c], b->theta_ch[c], a->n, lenient), "theta_ch");
        CHECK(fuzz_same_arr(a->p_ch[c], b->p_ch[c], a->n, lenient), "p_ch");
    }
#undef CHECK
}

/* a documented code: negative and known to dhpsf_strerror */
static int fuzz_is_error_code(int e) { return e < 0 && strcmp(dhpsf_strerror(e), dhpsf_strerror(-1000)) != 0; }

static int fuzz_all_zero(const void *p, size_t n)
{
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; i++)
        if (b[i]) return 0;
    return 1;
}

/* Lookups on a valid table must not misbehave (ASan/UBSan watch them). */
static void fuzz_lookups(const dhpsf_calib *cal)
{
    static const float th[] = {-1e30f, -180.0f, -0.5f, 0.0f, 1e-30f, 45.0f, 89.999f, 90.0f, 179.999f, 180.0f, 1e30f};
    size_t i;
    int c;
    float p, t;
    for (i = 0; i < sizeof th / sizeof th[0]; i++) (void)dhpsf_calib_z(cal, th[i], &p);
    (void)dhpsf_calib_z(cal, cal->theta_min_deg, &p);
    (void)dhpsf_calib_z(cal, cal->theta_max_deg, NULL);
    for (c = -1; c <= 3; c++) {
        (void)dhpsf_calib_at_z(cal, c, cal->z_mm[0], &t, &p);
        (void)dhpsf_calib_at_z(cal, c, cal->z_mm[cal->n - 1], &t, &p);
        (void)dhpsf_calib_at_z(cal, c, 0.5f * (cal->z_mm[0] + cal->z_mm[1]), &t, NULL);
    }
}

/* format -> parse must give the same calibration (lenient about 0
 * suggestions unless FUZZ_STRICT_TEXT), and formatting that again must give
 * the same text: the text form is a fixed point after one write. */
static void fuzz_text_roundtrip(const dhpsf_calib *cal, dhpsf_calib_buf *tmp)
{
    static char t1[DHPSF_CAL_MAX_SAMPLES * 7 * 20 + 4096], t2[sizeof t1];
    int n1 = dhpsf_calib_format(cal, NULL, 0), n2, line;
    dhpsf_err e;
    if (n1 <= 0 || (size_t)n1 >= sizeof t1) fuzz_fail("format size query");
    if (dhpsf_calib_format(cal, t1, (size_t)n1) != DHPSF_ERR_SIZE) fuzz_fail("format into a short buffer");
    if (dhpsf_calib_format(cal, t1, (size_t)n1 + 1) != n1) fuzz_fail("format length");
    e = dhpsf_calib_parse(t1, (size_t)n1, tmp, &line);
    if (e != DHPSF_OK) {
        fprintf(stderr, "written text does not parse: %s at line %d\n%s", dhpsf_strerror(e), line, t1);
        fuzz_fail("format -> parse");
    }
    fuzz_assert_same(cal, &tmp->cal, !FUZZ_STRICT_TEXT, "format -> parse");
    n2 = dhpsf_calib_format(&tmp->cal, t2, sizeof t2);
    if (n2 != n1 || memcmp(t1, t2, (size_t)n1) != 0) fuzz_fail("format is not a fixed point");
}
#endif
