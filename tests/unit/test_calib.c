/* Calibration text format (docs/calibration.md): good files parse to the
 * values they hold, bad files each give their own error code and line,
 * write/read is bit-exact, every prefix and random damage of a good file is
 * handled, and θ -> z interpolates, wraps and refuses (NaN) outside the range. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "testutil.h"

static dhpsf_calib_buf *new_buf(void) { return (dhpsf_calib_buf *)tu_xmalloc(sizeof(dhpsf_calib_buf)); }

/* Parses a committed file from an exactly sized heap copy (no NUL after
 * it), so an over-read shows under valgrind. */
static dhpsf_err parse_file(const char *name, dhpsf_calib_buf *buf, int *line)
{
    size_t len;
    char *text = tu_read_file(tu_data_path(name), &len), *exact;
    dhpsf_err e;
    if (!text) fail_msg("cannot read %s", tu_data_path(name));
    exact = (char *)tu_xmalloc(len);
    memcpy(exact, text, len);
    free(text);
    e = dhpsf_calib_parse(exact, len, buf, line);
    free(exact);
    return e;
}

static int same_float(float a, float b) { return memcmp(&a, &b, sizeof a) == 0; }

/* --------------------------------------------------------- good files */

static void test_parse_good(void **state)
{
    dhpsf_calib_buf *b = new_buf();
    int line = -1;
    (void)state;

    assert_int_equal(parse_file("good.cal", b, &line), DHPSF_OK);
    assert_int_equal(line, 0);
    assert_int_equal(b->cal.n, 3);
    assert_ptr_equal(b->cal.z_mm, b->z_mm);
    assert_ptr_equal(b->cal.theta_deg, b->theta_deg);
    assert_ptr_equal(b->cal.p_px, b->p_px);
    assert_true(same_float(b->cal.sigma_px, 1.30094337f));
    assert_true(same_float(b->cal.theta_min_deg, 4.9360981f));
    assert_true(same_float(b->cal.theta_max_deg, 174.982193f));
    assert_true(same_float(b->cal.p_min_px, 6.48978138f));
    assert_true(same_float(b->cal.p_max_px, 7.49482059f));
    assert_int_equal(b->cal.tile, 128);
    assert_int_equal(b->cal.q, 4);
    assert_true(same_float(b->cal.annulus_lo_px, 5.51631451f));
    assert_true(same_float(b->cal.annulus_hi_px, 8.61904335f));
    assert_true(same_float(b->cal.smooth_px, 0.975707531f));
    assert_true(same_float(b->cal.wiener_snr, 33.0f));
    assert_true(same_float(b->cal.conf_min, 6.0f));
    assert_true(same_float(b->z_mm[0], 950.0f) && same_float(b->z_mm[1], 1000.0f) && same_float(b->z_mm[2], 1050.0f));
    assert_true(same_float(b->theta_deg[1], 90.1f) && same_float(b->p_px[1], 7.0f));
    assert_int_equal(dhpsf_calib_validate(&b->cal), DHPSF_OK);

    assert_int_equal(parse_file("good_full.cal", b, &line), DHPSF_OK);
    assert_int_equal(b->cal.n, 21);
    assert_true(same_float(b->z_mm[20], 1050.0f) && same_float(b->theta_deg[20], 174.982193f));

    /* CRLF, tabs, blanks around words, header order free, no final newline,
     * no suggestions (all zero) */
    assert_int_equal(parse_file("good_crlf.cal", b, &line), DHPSF_OK);
    assert_int_equal(b->cal.n, 2);
    assert_true(same_float(b->cal.sigma_px, 1.3f));
    assert_true(same_float(b->theta_deg[1], 175.0f) && same_float(b->p_px[1], 7.5f));
    assert_int_equal(b->cal.tile, 0);
    assert_int_equal(b->cal.q, 0);
    assert_true(b->cal.annulus_hi_px == 0.0f && b->cal.smooth_px == 0.0f && b->cal.wiener_snr == 0.0f &&
                b->cal.conf_min == 0.0f);

    assert_int_equal(parse_file("good_decreasing.cal", b, &line), DHPSF_OK);
    assert_int_equal(b->cal.n, 4);
    assert_true(same_float(b->z_mm[2], 1000.5f) && same_float(b->theta_deg[3], 10.0f));
    assert_true(b->cal.theta_min_deg == 20.0f && b->cal.theta_max_deg == 150.0f);

    assert_int_equal(parse_file("good_unwrapped.cal", b, &line), DHPSF_OK);
    assert_int_equal(parse_file("good_negative.cal", b, &line), DHPSF_OK);
    free(b);
}

/* ---------------------------------------------------------- bad files */

static const struct {
    const char *file;
    dhpsf_err code;
    int line; /* expected line; -1 = any */
} bad_files[] = {
    {"bad_version2.cal", DHPSF_ERR_CAL_VERSION, 1},
    {"bad_version_word.cal", DHPSF_ERR_CAL_VERSION, 1},
    {"bad_version_extra.cal", DHPSF_ERR_CAL_VERSION, 1},
    {"bad_noversion.cal", DHPSF_ERR_CAL_VERSION, 3},
    {"bad_syntax_number.cal", DHPSF_ERR_CAL_SYNTAX, 4},
    {"bad_syntax_key.cal", DHPSF_ERR_CAL_SYNTAX, 8},
    {"bad_syntax_words.cal", DHPSF_ERR_CAL_SYNTAX, 5},
    {"bad_syntax_units.cal", DHPSF_ERR_CAL_SYNTAX, 3},
    {"bad_syntax_row.cal", DHPSF_ERR_CAL_SYNTAX, 20},
    {"bad_syntax_suggest.cal", DHPSF_ERR_CAL_SYNTAX, 8},
    {"bad_long_line.cal", DHPSF_ERR_CAL_SYNTAX, 4},
    {"bad_more_rows.cal", DHPSF_ERR_CAL_SYNTAX, 35},
    {"bad_after_end.cal", DHPSF_ERR_CAL_SYNTAX, 37},
    {"bad_truncated_mid.cal", DHPSF_ERR_CAL_TRUNCATED, -1},
    {"bad_noend.cal", DHPSF_ERR_CAL_TRUNCATED, -1},
    {"bad_fewrows.cal", DHPSF_ERR_CAL_TRUNCATED, 34},
    {"bad_nosamples.cal", DHPSF_ERR_CAL_TRUNCATED, 13},
    {"bad_nosigma.cal", DHPSF_ERR_CAL_TRUNCATED, 0},
    {"bad_nan.cal", DHPSF_ERR_CAL_NONFINITE, 18},
    {"bad_inf.cal", DHPSF_ERR_CAL_NONFINITE, 4},
    {"bad_overflow.cal", DHPSF_ERR_CAL_NONFINITE, 25},
    {"bad_samples_huge.cal", DHPSF_ERR_CAL_RANGE, 13},
    {"bad_samples_one.cal", DHPSF_ERR_CAL_RANGE, 13},
    {"bad_sigma_huge.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_p_zero.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_z_negative.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_span.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_theta_range.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_tile.cal", DHPSF_ERR_CAL_RANGE, 0},
    {"bad_monotone_theta.cal", DHPSF_ERR_CAL_MONOTONE, 0},
    {"bad_monotone_z.cal", DHPSF_ERR_CAL_MONOTONE, 0},
    {"bad_rgb_columns.cal", DHPSF_ERR_CAL_SYNTAX, 10},
    {"bad_rgb_late.cal", DHPSF_ERR_CAL_SYNTAX, 8},
    {"bad_channels2.cal", DHPSF_ERR_CAL_RANGE, 4},
    {"bad_rgb_direction.cal", DHPSF_ERR_CAL_MONOTONE, 0},
};

static void test_parse_bad(void **state)
{
    dhpsf_calib_buf *b = new_buf();
    size_t i;
    int failures = 0;
    (void)state;
    for (i = 0; i < sizeof bad_files / sizeof bad_files[0]; i++) {
        int line = -99;
        dhpsf_err e = parse_file(bad_files[i].file, b, &line);
        int ok = e == bad_files[i].code && (bad_files[i].line < 0 || line == bad_files[i].line);
        if (!ok) {
            print_message("%s: got %d (%s) line %d, expected %d (%s) line %d\n", bad_files[i].file, e,
                          dhpsf_strerror(e), line, bad_files[i].code, dhpsf_strerror(bad_files[i].code),
                          bad_files[i].line);
            failures++;
        }
        /* a failed parse leaves no half-filled view behind */
        assert_int_equal(b->cal.n, 0);
        assert_null(b->cal.z_mm);
        /* line_out may be NULL */
        assert_int_equal(parse_file(bad_files[i].file, b, NULL), e);
    }
    free(b);
    assert_int_equal(failures, 0);
}

/* Inputs made in memory: empty, only comments, NUL bytes, NULL pointers. */
static void test_parse_edge(void **state)
{
    dhpsf_calib_buf *b = new_buf();
    int line = -1;
    static const char good_min[] = "dhpsf-calibration 1\nsigma_px 1\ntheta_range 0 10\np_range 1 2\n"
                                   "samples 2\n1 0 1\n2 10 2\nend\n";
    char tmp[256];
    (void)state;
    assert_int_equal(dhpsf_calib_parse("", 0, b, &line), DHPSF_ERR_CAL_VERSION);
    assert_int_equal(dhpsf_calib_parse("# only a comment\n\n", 18, b, &line), DHPSF_ERR_CAL_VERSION);
    assert_int_equal(dhpsf_calib_parse(good_min, sizeof good_min - 1, b, &line), DHPSF_OK);
    /* a NUL inside a line */
    memcpy(tmp, good_min, sizeof good_min);
    tmp[25] = '\0'; /* inside "sigma_px 1" */
    assert_int_equal(dhpsf_calib_parse(tmp, sizeof good_min - 1, b, &line), DHPSF_ERR_CAL_SYNTAX);
    assert_int_equal(line, 2);
    /* len shorter than the NUL-terminated string: only len bytes count */
    assert_int_equal(dhpsf_calib_parse(good_min, sizeof good_min - 6, b, &line), DHPSF_ERR_CAL_TRUNCATED);
    assert_int_equal(dhpsf_calib_parse(NULL, 0, b, &line), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_parse(good_min, sizeof good_min - 1, NULL, &line), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_validate(NULL), DHPSF_ERR_ARG);
    free(b);
}

/* Every prefix of a good file: an error for each one that stops before the
 * end of "end", success (and the full file's values) for the others. Each
 * prefix lives in an exactly sized heap block; run under valgrind once. */
static void test_parse_prefixes(void **state)
{
    static const char *files[] = {"good_full.cal", "good.cal", "good_crlf.cal"};
    dhpsf_calib_buf *full = new_buf(), *b = new_buf();
    size_t fi;
    (void)state;
    for (fi = 0; fi < sizeof files / sizeof files[0]; fi++) {
        size_t len, k, end_pos;
        char *text = tu_read_file(tu_data_path(files[fi]), &len);
        const char *endw;
        assert_non_null(text);
        assert_int_equal(parse_file(files[fi], full, NULL), DHPSF_OK);
        /* position just after the final "end" keyword */
        endw = text;
        {
            const char *s = text, *last = NULL;
            while ((s = strstr(s, "\nend")) != NULL) { last = s; s++; }
            assert_non_null(last);
            endw = last + 4;
        }
        end_pos = (size_t)(endw - text);
        for (k = 0; k <= len; k++) {
            char *pre = (char *)tu_xmalloc(k);
            int line = -1;
            dhpsf_err e;
            memcpy(pre, text, k);
            e = dhpsf_calib_parse(pre, k, b, &line);
            if (k < end_pos) {
                if (e == DHPSF_OK) fail_msg("%s: prefix of %zu bytes parsed OK", files[fi], k);
                assert_true(e <= DHPSF_ERR_CAL_VERSION && e >= DHPSF_ERR_CAL_MONOTONE);
            } else if (e == DHPSF_OK) {
                assert_int_equal(b->cal.n, full->cal.n);
                assert_memory_equal(b->z_mm, full->z_mm, sizeof(float) * (size_t)full->cal.n);
                assert_memory_equal(b->theta_deg, full->theta_deg, sizeof(float) * (size_t)full->cal.n);
            } else {
                /* only a cut comment after "end" could differ; our files end cleanly */
                fail_msg("%s: prefix of %zu bytes (past end) failed with %d", files[fi], k, e);
            }
            free(pre);
        }
        free(text);
    }
    free(full);
    free(b);
}

/* Random damage (byte flips, deletions, insertions) of a good file: never a
 * crash, and whatever parses also validates. */
static void test_parse_mutations(void **state)
{
    size_t len;
    char *text = tu_read_file(tu_data_path("good_full.cal"), &len);
    dhpsf_calib_buf *b = new_buf();
    static const char alphabet[] = "0123456789.-+eE \t\n\r#naifx";
    tu_rng r;
    int it, ok = 0, codes[16] = {0};
    (void)state;
    assert_non_null(text);
    tu_rng_seed(&r, 2024);
    for (it = 0; it < 3000; it++) {
        char *m = (char *)tu_xmalloc(len + 8);
        size_t n = len, pos;
        int k, edits = 1 + (int)(tu_rng_u64(&r) % 3);
        dhpsf_err e;
        memcpy(m, text, len);
        for (k = 0; k < edits; k++) {
            pos = (size_t)(tu_rng_u64(&r) % n);
            switch (tu_rng_u64(&r) % 3) {
            case 0: m[pos] = alphabet[tu_rng_u64(&r) % (sizeof alphabet - 1)]; break;
            case 1: memmove(m + pos, m + pos + 1, n - pos - 1); n--; break;
            default:
                memmove(m + pos + 1, m + pos, n - pos);
                m[pos] = alphabet[tu_rng_u64(&r) % (sizeof alphabet - 1)];
                n++;
            }
        }
        e = dhpsf_calib_parse(m, n, b, NULL);
        assert_true(e <= 0 && e >= DHPSF_ERR_CAL_MONOTONE);
        codes[-e]++;
        if (e == DHPSF_OK) {
            ok++;
            assert_int_equal(dhpsf_calib_validate(&b->cal), DHPSF_OK);
        }
        free(m);
    }
    print_message("mutations: %d parsed OK; version %d syntax %d truncated %d nonfinite %d range %d monotone %d\n", ok,
                  codes[5], codes[6], codes[7], codes[8], codes[9], codes[10]);
    free(text);
    free(b);
}

/* ---------------------------------------------------------- round trip */

static float pos_rand(tu_rng *r, double lo_exp, double hi_exp)
{
    return (float)pow(10.0, lo_exp + (hi_exp - lo_exp) * tu_rng_uniform(r));
}

/* A random valid calibration with awkward numbers: many digits, tiny and
 * large magnitudes, exponents, a denormal. */
static void random_calib(tu_rng *r, tu_calib *c, int n)
{
    int i, dir = (tu_rng_u64(r) & 1) ? 1 : -1;
    float span = pos_rand(r, -2.0, 2.2), lo, hi, pmin = 1e30f, pmax = 0.0f;
    memset(c, 0, sizeof *c);
    if (span > 170.0f) span = 170.0f;
    c->z[0] = pos_rand(r, -3.0, 4.0);
    c->theta[0] = (float)(tu_rng_uniform(r) * 2000.0 - 1000.0);
    for (i = 0; i < n; i++) {
        if (i > 0) {
            float z = c->z[i - 1] * (1.0f + 0.01f * pos_rand(r, -6.0, 0.0));
            float t = c->theta[i - 1] + (float)dir * span / (float)n * (float)(0.2 + 0.8 * tu_rng_uniform(r));
            if (!(z > c->z[i - 1])) z = nextafterf(c->z[i - 1], INFINITY);
            if (!(dir > 0 ? t > c->theta[i - 1] : t < c->theta[i - 1]))
                t = nextafterf(c->theta[i - 1], dir > 0 ? INFINITY : -INFINITY);
            c->z[i] = z;
            c->theta[i] = t;
        }
        c->p[i] = i == 1 ? 1e-40f : pos_rand(r, -6.0, 2.4); /* a denormal, and up to ~251 */
        if (c->p[i] < pmin) pmin = c->p[i];
        if (c->p[i] > pmax) pmax = c->p[i];
    }
    if (c->z[n - 1] > 1e6f) { /* keep z in range: rescale */
        for (i = 0; i < n; i++) c->z[i] = (float)(c->z[i] * (9.9e5 / c->z[n - 1]));
        for (i = 1; i < n; i++)
            if (!(c->z[i] > c->z[i - 1])) c->z[i] = nextafterf(c->z[i - 1], INFINITY);
    }
    lo = dir > 0 ? c->theta[0] : c->theta[n - 1];
    hi = dir > 0 ? c->theta[n - 1] : c->theta[0];
    c->cal.n = n;
    c->cal.z_mm = c->z;
    c->cal.theta_deg = c->theta;
    c->cal.p_px = c->p;
    c->cal.sigma_px = pos_rand(r, -3.0, 1.8);
    c->cal.theta_min_deg = lo + (hi - lo) * (float)(0.3 * tu_rng_uniform(r));
    c->cal.theta_max_deg = hi - (hi - lo) * (float)(0.3 * tu_rng_uniform(r));
    if (!(c->cal.theta_min_deg < c->cal.theta_max_deg)) { c->cal.theta_min_deg = lo; c->cal.theta_max_deg = hi; }
    c->cal.p_min_px = pmin;
    c->cal.p_max_px = pmax;
    if (tu_rng_u64(r) & 1) {
        c->cal.tile = 32 << (tu_rng_u64(r) % 6);
        c->cal.q = (int)(tu_rng_u64(r) % 9);
        /* a suggested annulus starts above 0; a suggested SNR is >= 1 */
        c->cal.annulus_lo_px = (float)(tu_rng_uniform(r) * 10.0) + 1e-3f;
        c->cal.annulus_hi_px = c->cal.annulus_lo_px + pos_rand(r, -3.0, 2.0);
        c->cal.smooth_px = pos_rand(r, -5.0, 1.5);
        c->cal.wiener_snr = 1.0f + pos_rand(r, -3.0, 5.9);
        c->cal.conf_min = pos_rand(r, -7.0, 5.9);
    }
}

static void check_same(const dhpsf_calib *a, const dhpsf_calib *b)
{
    int i;
    assert_int_equal(a->n, b->n);
    for (i = 0; i < a->n; i++) {
        if (!same_float(a->z_mm[i], b->z_mm[i]) || !same_float(a->theta_deg[i], b->theta_deg[i]) ||
            !same_float(a->p_px[i], b->p_px[i]))
            fail_msg("sample %d: wrote %.9g %.9g %.9g, read %.9g %.9g %.9g", i, (double)a->z_mm[i],
                     (double)a->theta_deg[i], (double)a->p_px[i], (double)b->z_mm[i], (double)b->theta_deg[i],
                     (double)b->p_px[i]);
    }
    assert_true(same_float(a->sigma_px, b->sigma_px));
    assert_true(same_float(a->theta_min_deg, b->theta_min_deg));
    assert_true(same_float(a->theta_max_deg, b->theta_max_deg));
    assert_true(same_float(a->p_min_px, b->p_min_px));
    assert_true(same_float(a->p_max_px, b->p_max_px));
    assert_int_equal(a->tile, b->tile);
    assert_int_equal(a->q, b->q);
    assert_true(same_float(a->annulus_lo_px, b->annulus_lo_px));
    assert_true(same_float(a->annulus_hi_px, b->annulus_hi_px));
    assert_true(same_float(a->smooth_px, b->smooth_px));
    assert_true(same_float(a->wiener_snr, b->wiener_snr));
    assert_true(same_float(a->conf_min, b->conf_min));
}

static void test_round_trip(void **state)
{
    tu_calib *c = (tu_calib *)tu_xmalloc(sizeof *c);
    dhpsf_calib_buf *b = new_buf();
    size_t cap = 1 << 17;
    char *text = (char *)tu_xmalloc(cap);
    tu_rng r;
    int it;
    long floats = 0;
    (void)state;
    tu_rng_seed(&r, 7);
    for (it = 0; it < 300; it++) {
        int n = it < 3 ? DHPSF_CAL_MAX_SAMPLES : it < 6 ? 2 : tu_rng_range(&r, 2, 200);
        int len, line = -1;
        dhpsf_err e;
        random_calib(&r, c, n);
        e = dhpsf_calib_validate(&c->cal);
        if (e) fail_msg("generator made an invalid calibration (%d) at iteration %d", e, it);
        len = dhpsf_calib_format(&c->cal, text, cap);
        assert_true(len > 0);
        assert_int_equal((size_t)len, strlen(text));
        e = dhpsf_calib_parse(text, (size_t)len, b, &line);
        if (e) fail_msg("iteration %d: re-parse failed %d at line %d", it, e, line);
        check_same(&c->cal, &b->cal);
        floats += 3L * n + 11;
    }
    print_message("round trip: 300 calibrations, %ld floats bit-identical\n", floats);
    free(c);
    free(b);
    free(text);
}

/* Every float between 1e-4 and 1e9 in a coarse sweep, plus edge values,
 * through the writer as z (other columns fixed). */
static void test_round_trip_float_sweep(void **state)
{
    static tu_calib c;
    dhpsf_calib_buf *b = new_buf();
    size_t cap = 1 << 17;
    char *text = (char *)tu_xmalloc(cap);
    uint32_t bits = 0x38d1b717u; /* ~1e-4 */
    long tested = 0;
    (void)state;
    while (1) {
        int i, len;
        tu_calib_default(&c);
        for (i = 0; i < 1000; i++) {
            float v;
            memcpy(&v, &bits, sizeof v);
            if (!(v <= 1e6f)) break;
            c.z[i] = v;
            bits += 1021u; /* odd stride: mixes every mantissa pattern */
        }
        if (i < 2) break;
        c.cal.n = i;
        for (; i > 0; i--) { c.theta[i - 1] = 5.0f + 0.1f * (float)(i - 1); c.p[i - 1] = 7.0f; }
        c.cal.theta_min_deg = c.theta[0];
        c.cal.theta_max_deg = c.theta[c.cal.n - 1];
        c.cal.p_min_px = c.cal.p_max_px = 7.0f;
        len = dhpsf_calib_format(&c.cal, text, cap);
        assert_true(len > 0);
        assert_int_equal(dhpsf_calib_parse(text, (size_t)len, b, NULL), DHPSF_OK);
        check_same(&c.cal, &b->cal);
        tested += c.cal.n;
        if (c.cal.n < 1000) break;
    }
    print_message("float sweep: %ld z values from 1e-4 to 1e6 bit-identical\n", tested);
    assert_true(tested > 200000);
    free(b);
    free(text);
}

static void test_format_sizes(void **state)
{
    tu_calib c;
    char *text = (char *)tu_xmalloc(8192);
    int len, need;
    (void)state;
    tu_calib_default(&c);
    len = dhpsf_calib_format(&c.cal, text, 8192);
    assert_true(len > 0);
    need = dhpsf_calib_format(&c.cal, NULL, 0); /* size query */
    assert_int_equal(need, len);
    assert_int_equal(dhpsf_calib_format(&c.cal, text, (size_t)len + 1), len);
    memset(text, 'X', 8192);
    assert_int_equal(dhpsf_calib_format(&c.cal, text, (size_t)len), DHPSF_ERR_SIZE);
    assert_true(text[len] == 'X'); /* nothing written at or past cap */
    memset(text, 'X', 8192);
    assert_int_equal(dhpsf_calib_format(&c.cal, text, 10), DHPSF_ERR_SIZE);
    assert_true(text[10] == 'X');
    assert_int_equal(dhpsf_calib_format(NULL, text, 8192), DHPSF_ERR_ARG);
    c.cal.sigma_px = -1.0f;
    assert_int_equal(dhpsf_calib_format(&c.cal, text, 8192), DHPSF_ERR_CAL_RANGE);
    free(text);
}

/* ---------------------------------------------------------------- θ -> z */

static void test_calib_z(void **state)
{
    tu_calib c;
    dhpsf_calib_buf *b = new_buf();
    float p, z;
    double t, worst = 0.0;
    (void)state;
    tu_calib_default(&c); /* z 950..1050 <- θ 5..175, p 6.5..7.5 */
    z = dhpsf_calib_z(&c.cal, 5.0f, &p);
    assert_true(fabsf(z - 950.0f) < 1e-4f && fabsf(p - 6.5f) < 1e-5f);
    z = dhpsf_calib_z(&c.cal, 175.0f, &p);
    assert_true(fabsf(z - 1050.0f) < 1e-4f && fabsf(p - 7.5f) < 1e-5f);
    z = dhpsf_calib_z(&c.cal, 90.0f, &p);
    assert_true(fabsf(z - 1000.0f) < 1e-3f && fabsf(p - 7.0f) < 1e-5f);
    assert_true(isnan(dhpsf_calib_z(&c.cal, 90.0f, NULL)) == 0);
    for (t = 5.0; t <= 175.0; t += 0.37) {
        double d = fabs(dhpsf_calib_z(&c.cal, (float)t, &p) - (950.0 + (t - 5.0) / 1.7));
        if (d > worst) worst = d;
        assert_true(fabs(p - (6.5 + (t - 5.0) / 170.0)) < 1e-4);
    }
    assert_true(worst < 2e-3);
    /* outside the calibrated range: NaN, never the nearest end */
    p = 0.0f;
    assert_true(isnan(dhpsf_calib_z(&c.cal, 4.99f, &p)) && isnan(p));
    assert_true(isnan(dhpsf_calib_z(&c.cal, 175.01f, &p)) && isnan(p));
    assert_true(isnan(dhpsf_calib_z(&c.cal, 0.0f, &p)));
    assert_true(isnan(dhpsf_calib_z(&c.cal, 179.99f, &p)));
    assert_true(isnan(dhpsf_calib_z(&c.cal, NAN, &p)) && isnan(p));
    assert_true(isnan(dhpsf_calib_z(NULL, 90.0f, &p)) && isnan(p));
    /* θ + 180 (and − 180) is the same orientation */
    assert_true(fabsf(dhpsf_calib_z(&c.cal, 270.0f, NULL) - 1000.0f) < 1e-3f);
    assert_true(fabsf(dhpsf_calib_z(&c.cal, -90.0f, NULL) - 1000.0f) < 1e-3f);

    /* piecewise linear through uneven samples (good.cal: 950/4.936, 1000/90.1, 1050/174.98) */
    assert_int_equal(parse_file("good.cal", b, NULL), DHPSF_OK);
    z = dhpsf_calib_z(&b->cal, 47.5f, &p);
    assert_true(fabs(z - (950.0 + 50.0 * (47.5 - 4.9360981) / (90.1 - 4.9360981))) < 1e-3);
    assert_true(fabs(p - (6.48978138 + 0.51021862 * (47.5 - 4.9360981) / (90.1 - 4.9360981))) < 1e-5);
    z = dhpsf_calib_z(&b->cal, 120.0f, &p);
    assert_true(fabs(z - (1000.0 + 50.0 * (120.0 - 90.1) / (174.982193 - 90.1))) < 1e-3);

    /* unwrapped table 100..260: measured 10 is 190 */
    assert_int_equal(parse_file("good_unwrapped.cal", b, NULL), DHPSF_OK);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 10.0f, &p) - 1006.25f) < 1e-3f);
    assert_true(fabsf(p - 6.5625f) < 1e-5f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 170.0f, NULL) - 993.75f) < 1e-3f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 100.0f, NULL) - 950.0f) < 1e-3f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 80.0f, NULL) - 1050.0f) < 1e-3f); /* 260 */
    assert_true(isnan(dhpsf_calib_z(&b->cal, 90.0f, NULL)));                  /* 270: outside */
    assert_true(isnan(dhpsf_calib_z(&b->cal, 99.0f, NULL)));

    /* negative θ: -80..80 */
    assert_int_equal(parse_file("good_negative.cal", b, NULL), DHPSF_OK);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 170.0f, NULL) - 993.75f) < 1e-3f); /* -10 */
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 10.0f, NULL) - 1006.25f) < 1e-3f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 0.0f, NULL) - 1000.0f) < 1e-3f);
    assert_true(isnan(dhpsf_calib_z(&b->cal, 90.0f, NULL)));

    /* θ decreasing with z, range narrowed to 20..150 (table 170..10) */
    assert_int_equal(parse_file("good_decreasing.cal", b, NULL), DHPSF_OK);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 120.0f, &p) - 950.0f) < 1e-3f && fabsf(p - 6.0f) < 1e-5f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 60.0f, &p) - 1000.5f) < 1e-3f && fabsf(p - 8.0f) < 1e-5f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 90.0f, &p) - 975.25f) < 1e-3f && fabsf(p - 7.0f) < 1e-5f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 150.0f, &p) - 920.0f) < 1e-3f && fabsf(p - 5.4f) < 1e-5f);
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 20.0f, &p) - 1080.1f) < 1e-3f && fabsf(p - 8.8f) < 1e-5f);
    assert_true(isnan(dhpsf_calib_z(&b->cal, 15.0f, &p)) && isnan(p)); /* in the table, outside the range */
    assert_true(isnan(dhpsf_calib_z(&b->cal, 160.0f, &p)));
    /* monotone: z decreases as θ grows, everywhere in the range */
    {
        float prev = INFINITY;
        for (t = 20.0; t <= 150.0; t += 0.25) {
            z = dhpsf_calib_z(&b->cal, (float)t, NULL);
            assert_true(z < prev);
            prev = z;
        }
    }
    free(b);
}

/* Per-colour tables (channels 3): parse, depth table = green, round trip,
 * θ/p at z per channel. */
static void test_channels(void **state)
{
    dhpsf_calib_buf *b = new_buf(), *b2 = new_buf();
    char *text = (char *)tu_xmalloc(1 << 17);
    float th, p;
    tu_rng r;
    int it, ch, len, trips = 0;
    (void)state;
    assert_int_equal(parse_file("good_rgb.cal", b, NULL), DHPSF_OK);
    assert_int_equal(b->cal.channels, 3);
    assert_int_equal(b->cal.n, 3);
    assert_true(same_float(b->theta_ch[0][1], 84.0f) && same_float(b->p_ch[2][2], 7.0f));
    for (it = 0; it < 3; it++) {
        assert_true(same_float(b->theta_deg[it], b->theta_ch[1][it]));
        assert_true(same_float(b->p_px[it], b->p_ch[1][it]));
    }
    /* θ, p of each channel at z: interpolated in z, unwrapped */
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 0, 975.0f, &th, &p), DHPSF_OK);
    assert_true(fabsf(th - 42.0f) < 1e-4f && fabsf(p - 7.25f) < 1e-5f);
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 2, 1050.0f, &th, &p), DHPSF_OK);
    assert_true(same_float(th, 180.0f) && same_float(p, 7.0f));
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 1, 1025.0f, &th, NULL), DHPSF_OK);
    assert_true(fabsf(th - 132.5f) < 1e-4f);
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 0, 949.9f, &th, &p), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 0, 1050.1f, &th, &p), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_at_z(&b->cal, 3, 1000.0f, &th, &p), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_at_z(&b->cal, -1, 1000.0f, &th, &p), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_at_z(NULL, 0, 1000.0f, &th, &p), DHPSF_ERR_ARG);
    /* z(θ) still answers from the green table */
    assert_true(fabsf(dhpsf_calib_z(&b->cal, 90.0f, &p) - 1000.0f) < 1e-3f && fabsf(p - 7.0f) < 1e-5f);
    /* a single-table calibration answers every channel from its one table */
    assert_int_equal(parse_file("good.cal", b2, NULL), DHPSF_OK);
    for (ch = 0; ch < 3; ch++) {
        assert_int_equal(dhpsf_calib_at_z(&b2->cal, ch, 1000.0f, &th, &p), DHPSF_OK);
        assert_true(same_float(th, 90.1f) && same_float(p, 7.0f));
    }
    /* write/read, bit for bit, with random per-channel offsets */
    tu_rng_seed(&r, 99);
    for (it = 0; it < 50; it++) {
        static tu_calib c;
        static float tch[3][DHPSF_CAL_MAX_SAMPLES], pch[3][DHPSF_CAL_MAX_SAMPLES];
        int n = tu_rng_range(&r, 2, 300), i;
        random_calib(&r, &c, n);
        for (ch = 0; ch < 3; ch++) {
            float off = (float)(tu_rng_uniform(&r) * 4.0 - 2.0), sc = (float)(0.9 + 0.2 * tu_rng_uniform(&r));
            for (i = 0; i < n; i++) {
                tch[ch][i] = ch == 1 ? c.theta[i] : c.theta[i] + off;
                pch[ch][i] = ch == 1 ? c.p[i] : fminf(c.p[i] * sc, 256.0f);
                if (i > 0 && !(c.theta[n - 1] > c.theta[0] ? tch[ch][i] > tch[ch][i - 1] : tch[ch][i] < tch[ch][i - 1]))
                    tch[ch][i] = nextafterf(tch[ch][i - 1], c.theta[n - 1] > c.theta[0] ? INFINITY : -INFINITY);
            }
            c.cal.theta_ch[ch] = tch[ch];
            c.cal.p_ch[ch] = pch[ch];
        }
        c.cal.channels = 3;
        if (dhpsf_calib_validate(&c.cal) != DHPSF_OK) continue; /* e.g. an offset pushed a span past 180 */
        len = dhpsf_calib_format(&c.cal, text, 1 << 17);
        assert_true(len > 0);
        assert_int_equal(dhpsf_calib_parse(text, (size_t)len, b, NULL), DHPSF_OK);
        assert_int_equal(b->cal.channels, 3);
        check_same(&c.cal, &b->cal);
        for (ch = 0; ch < 3; ch++) {
            assert_memory_equal(b->theta_ch[ch], tch[ch], sizeof(float) * (size_t)n);
            assert_memory_equal(b->p_ch[ch], pch[ch], sizeof(float) * (size_t)n);
        }
        trips++;
    }
    print_message("channels 3: %d of 50 random tables round-tripped bit for bit\n", trips);
    assert_true(trips >= 40);
    free(b);
    free(b2);
    free(text);
}

static void test_validate(void **state)
{
    tu_calib c;
    (void)state;
    tu_calib_default(&c);
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_OK);
    c.cal.n = 1;
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_RANGE);
    c.cal.n = DHPSF_CAL_MAX_SAMPLES + 1;
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_RANGE);
    tu_calib_default(&c);
    c.theta[3] = NAN;
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_NONFINITE);
    tu_calib_default(&c);
    c.cal.sigma_px = INFINITY;
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_NONFINITE);
    tu_calib_default(&c);
    c.theta[10] = c.theta[9];
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_MONOTONE);
    tu_calib_default(&c);
    c.z[20] = c.z[19];
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_MONOTONE);
    tu_calib_linear(&c, 21, 950.0f, 1050.0f, 0.0f, 180.0f, 6.5f, 7.5f, 1.3f); /* span 180: ambiguous */
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_RANGE);
    tu_calib_linear(&c, 21, 950.0f, 1050.0f, 0.0f, 179.9f, 6.5f, 7.5f, 1.3f);
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_OK);
    tu_calib_default(&c);
    c.cal.p_max_px = 6.0f; /* below p_min */
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_RANGE);
    tu_calib_default(&c);
    c.cal.z_mm = NULL;
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parse_good),
        cmocka_unit_test(test_parse_bad),
        cmocka_unit_test(test_parse_edge),
        cmocka_unit_test(test_parse_prefixes),
        cmocka_unit_test(test_parse_mutations),
        cmocka_unit_test(test_round_trip),
        cmocka_unit_test(test_round_trip_float_sweep),
        cmocka_unit_test(test_format_sizes),
        cmocka_unit_test(test_calib_z),
        cmocka_unit_test(test_channels),
        cmocka_unit_test(test_validate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
