/* The calibration blob (docs/calibration-blob.md): text and blob forms give
 * the same dhpsf_calib bit for bit and the same processing output; every
 * truncation and every single-bit flip of a valid blob is an error; a
 * misaligned view is refused while the copying loader works; the layout is
 * frozen by a golden header. (The C-header form is compared with these two
 * in tests/cli/test_caltool.sh, which compiles a generated header.) */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "dhpsf/calib_blob.h"
#include "testutil.h"

/* ------------------------------------------------------------ fixtures */

typedef struct {
    dhpsf_calib cal;
    float z[64], th[64], p[64], thc[3][64], pc[3][64];
} fixture;

/* Per-colour tables with values that are not short decimals (sin terms),
 * so the text form's 9 digits are exercised. */
static void make_rgb(fixture *f, int n)
{
    int i, c;
    memset(f, 0, sizeof *f);
    for (i = 0; i < n; i++) {
        double u = (double)i / (n - 1);
        f->z[i] = (float)(940.0 + 120.0 * u + 0.3 * sin(7.0 * u));
        for (c = 0; c < 3; c++) {
            f->thc[c][i] = (float)(10.0 + 4.1 * (c - 1) + 158.0 * u + 1.7 * sin(3.0 * u + c));
            f->pc[c][i] = (float)(6.4 + 0.45 * (c - 1) + 1.2 * u + 0.01 * cos(5.0 * u));
        }
        f->th[i] = f->thc[1][i];
        f->p[i] = f->pc[1][i];
    }
    f->cal.n = n;
    f->cal.z_mm = f->z;
    f->cal.theta_deg = f->th;
    f->cal.p_px = f->p;
    f->cal.sigma_px = 1.2731f;
    f->cal.theta_min_deg = f->th[0] + 0.37f;
    f->cal.theta_max_deg = f->th[n - 1] - 0.11f;
    f->cal.p_min_px = f->p[0];
    f->cal.p_max_px = f->p[n - 1];
    f->cal.tile = 128;
    f->cal.q = 4;
    f->cal.annulus_lo_px = 0.85f * f->p[0];
    f->cal.annulus_hi_px = 1.15f * f->p[n - 1];
    f->cal.smooth_px = 0.954825f;
    f->cal.wiener_snr = 33.0f;
    f->cal.conf_min = 6.0f;
    f->cal.channels = 3;
    for (c = 0; c < 3; c++) {
        f->cal.theta_ch[c] = f->thc[c];
        f->cal.p_ch[c] = f->pc[c];
    }
}

static void make_single(fixture *f, int n)
{
    make_rgb(f, n);
    f->cal.channels = 1;
    memset(f->cal.theta_ch, 0, sizeof f->cal.theta_ch);
    memset(f->cal.p_ch, 0, sizeof f->cal.p_ch);
    f->cal.tile = 0;        /* some suggestions unset: 0 must survive too */
    f->cal.smooth_px = 0.0f;
}

/* The text form of cal, parsed: what a user's file gives. */
static void via_text(const dhpsf_calib *cal, dhpsf_calib_buf *buf)
{
    int need = dhpsf_calib_format(cal, NULL, 0), line = -1;
    char *text;
    assert_true(need > 0);
    text = (char *)tu_xmalloc((size_t)need + 1);
    assert_int_equal(dhpsf_calib_format(cal, text, (size_t)need + 1), need);
    assert_int_equal(dhpsf_calib_parse(text, (size_t)need, buf, &line), DHPSF_OK);
    free(text);
}

/* A blob in malloc'd (hence aligned) memory with `slack` bytes of room. */
static unsigned char *blob_of(const dhpsf_calib *cal, size_t *len, size_t slack)
{
    size_t size = dhpsf_calib_blob_size(cal), w = 0;
    unsigned char *b;
    assert_true(size > 0);
    b = (unsigned char *)tu_xmalloc(size + slack + 1);
    assert_int_equal(dhpsf_calib_blob_write(cal, b, size, &w), DHPSF_OK);
    assert_int_equal(w, size);
    *len = size;
    return b;
}

static int same_f(const float *a, const float *b, int n)
{
    return (a == NULL) == (b == NULL) && (a == NULL || memcmp(a, b, (size_t)n * sizeof *a) == 0);
}

/* Every field, floats compared as bits; pointers only by NULL-ness. */
static void assert_same_calib(const dhpsf_calib *a, const dhpsf_calib *b)
{
    int c;
    assert_int_equal(a->n, b->n);
    assert_int_equal(a->channels, b->channels);
    assert_int_equal(a->tile, b->tile);
    assert_int_equal(a->q, b->q);
    assert_true(same_f(a->z_mm, b->z_mm, a->n));
    assert_true(same_f(a->theta_deg, b->theta_deg, a->n));
    assert_true(same_f(a->p_px, b->p_px, a->n));
    assert_true(same_f(&a->sigma_px, &b->sigma_px, 1));
    assert_true(same_f(&a->theta_min_deg, &b->theta_min_deg, 1));
    assert_true(same_f(&a->theta_max_deg, &b->theta_max_deg, 1));
    assert_true(same_f(&a->p_min_px, &b->p_min_px, 1));
    assert_true(same_f(&a->p_max_px, &b->p_max_px, 1));
    assert_true(same_f(&a->annulus_lo_px, &b->annulus_lo_px, 1));
    assert_true(same_f(&a->annulus_hi_px, &b->annulus_hi_px, 1));
    assert_true(same_f(&a->smooth_px, &b->smooth_px, 1));
    assert_true(same_f(&a->wiener_snr, &b->wiener_snr, 1));
    assert_true(same_f(&a->conf_min, &b->conf_min, 1));
    for (c = 0; c < 3; c++) {
        assert_true(same_f(a->theta_ch[c], b->theta_ch[c], a->n));
        assert_true(same_f(a->p_ch[c], b->p_ch[c], a->n));
    }
}

static int all_zero(const void *p, size_t n)
{
    const unsigned char *b = (const unsigned char *)p;
    size_t i;
    for (i = 0; i < n; i++)
        if (b[i]) return 0;
    return 1;
}

static void put_le32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)v;
    b[1] = (unsigned char)(v >> 8);
    b[2] = (unsigned char)(v >> 16);
    b[3] = (unsigned char)(v >> 24);
}

/* After editing a header field: a valid CRC again, so the check after it runs. */
static void fix_crc(unsigned char *b, size_t len) { put_le32(b + len - 4, dhpsf_calib_blob_crc32(b, len - 4)); }

/* --------------------------------------------------------------- tests */

static void test_crc32_reference(void **state)
{
    (void)state;
    assert_int_equal(dhpsf_calib_blob_crc32("123456789", 9), 0xCBF43926u);
    assert_int_equal(dhpsf_calib_blob_crc32("", 0), 0u);
    assert_int_equal(dhpsf_calib_blob_crc32("a", 1), 0xE8B7BE43u);
}

/* text -> struct -> blob -> view / load: the same struct bit for bit, and
 * the blob formats back to the same text. */
static void roundtrip(const fixture *f)
{
    dhpsf_calib_buf *text = (dhpsf_calib_buf *)tu_xmalloc(sizeof *text);
    dhpsf_calib_buf *loaded = (dhpsf_calib_buf *)tu_xmalloc(sizeof *loaded);
    dhpsf_calib view;
    size_t len, len2;
    unsigned char *b, *b2;
    char *t1, *t2;
    int need;
    via_text(&f->cal, text);
    assert_same_calib(&text->cal, &f->cal);   /* the text form is lossless for this table */
    b = blob_of(&text->cal, &len, 0);
    assert_int_equal(len, (size_t)DHPSF_CALIB_BLOB_HEADER_BYTES + 4u * (size_t)f->cal.n * (f->cal.channels == 3 ? 7u : 3u) + 4u);
    assert_int_equal(dhpsf_calib_blob_view(b, len, &view), DHPSF_OK);
    assert_same_calib(&view, &text->cal);
    /* zero copy: the arrays live in the blob */
    assert_ptr_equal(view.z_mm, (const float *)(const void *)(b + DHPSF_CALIB_BLOB_HEADER_BYTES));
    assert_int_equal(dhpsf_calib_blob_load(b, len, loaded), DHPSF_OK);
    assert_same_calib(&loaded->cal, &text->cal);
    assert_ptr_equal(loaded->cal.z_mm, loaded->z_mm);
    /* blob of the view = the same bytes */
    b2 = blob_of(&view, &len2, 0);
    assert_int_equal(len2, len);
    assert_memory_equal(b, b2, len);
    /* and the same text */
    need = dhpsf_calib_format(&view, NULL, 0);
    assert_int_equal(need, dhpsf_calib_format(&text->cal, NULL, 0));
    t1 = (char *)tu_xmalloc((size_t)need + 1);
    t2 = (char *)tu_xmalloc((size_t)need + 1);
    assert_int_equal(dhpsf_calib_format(&view, t1, (size_t)need + 1), need);
    assert_int_equal(dhpsf_calib_format(&text->cal, t2, (size_t)need + 1), need);
    assert_memory_equal(t1, t2, (size_t)need);
    free(t1);
    free(t2);
    free(b);
    free(b2);
    free(text);
    free(loaded);
}

static void test_roundtrip_rgb(void **state)
{
    fixture f;
    (void)state;
    make_rgb(&f, 25);
    roundtrip(&f);
    make_rgb(&f, 2);
    roundtrip(&f);
    make_rgb(&f, 64);
    roundtrip(&f);
}

static void test_roundtrip_single(void **state)
{
    fixture f;
    tu_calib tc;
    (void)state;
    make_single(&f, 21);
    roundtrip(&f);
    tu_calib_default(&tc);
    {
        fixture g;
        memset(&g, 0, sizeof g);
        g.cal = tc.cal;
        g.cal.channels = 1;   /* 0 reads back as 1 from text and blob alike */
        roundtrip(&g);
    }
}

/* The largest table the format allows, and channels 0 stored as 1. */
static void test_max_and_channels0(void **state)
{
    static float z[DHPSF_CAL_MAX_SAMPLES], th[DHPSF_CAL_MAX_SAMPLES], p[DHPSF_CAL_MAX_SAMPLES];
    dhpsf_calib cal, view;
    unsigned char *b;
    size_t len;
    int i;
    (void)state;
    for (i = 0; i < DHPSF_CAL_MAX_SAMPLES; i++) {
        z[i] = 500.0f + 0.5f * (float)i;
        th[i] = 170.0f - 0.16f * (float)i;   /* decreasing θ is allowed */
        p[i] = 5.0f + 0.001f * (float)i;
    }
    memset(&cal, 0, sizeof cal);
    cal.n = DHPSF_CAL_MAX_SAMPLES;
    cal.z_mm = z;
    cal.theta_deg = th;
    cal.p_px = p;
    cal.sigma_px = 1.0f;
    cal.theta_min_deg = th[DHPSF_CAL_MAX_SAMPLES - 1];
    cal.theta_max_deg = th[0];
    cal.p_min_px = p[0];
    cal.p_max_px = p[DHPSF_CAL_MAX_SAMPLES - 1];
    cal.channels = 0;
    b = blob_of(&cal, &len, 0);
    assert_int_equal(len, (size_t)DHPSF_CALIB_BLOB_HEADER_BYTES + 12u * DHPSF_CAL_MAX_SAMPLES + 4u);
    assert_true(len < (size_t)DHPSF_CALIB_BLOB_MAX_BYTES);
    assert_int_equal(dhpsf_calib_blob_view(b, len, &view), DHPSF_OK);
    assert_int_equal(view.channels, 1);
    cal.channels = 1;
    assert_same_calib(&view, &cal);
    free(b);
}

static void test_write_errors(void **state)
{
    fixture f;
    unsigned char buf[2048];
    size_t size, w = 123;
    (void)state;
    make_rgb(&f, 25);
    size = dhpsf_calib_blob_size(&f.cal);
    assert_int_equal(size, 72u + 4u * 25u * 7u + 4u);
    assert_true(size + 64 < sizeof buf);
    /* too small: an error and not one byte written */
    memset(buf, 0xA5, sizeof buf);
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, buf, size - 1, &w), DHPSF_ERR_SIZE);
    assert_int_equal(w, 0);
    {
        size_t i;
        for (i = 0; i < sizeof buf; i++) assert_int_equal(buf[i], 0xA5);
    }
    /* exact size: nothing past it written */
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, buf, size, &w), DHPSF_OK);
    assert_int_equal(w, size);
    {
        size_t i;
        for (i = size; i < sizeof buf; i++) assert_int_equal(buf[i], 0xA5);
    }
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, buf, size, NULL), DHPSF_OK);
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, NULL, size, &w), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_blob_write(NULL, buf, size, &w), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_blob_size(NULL), 0);
    /* a per-colour depth table that is not green is not a valid calibration */
    f.th[3] += 0.01f;
    assert_int_equal(dhpsf_calib_blob_size(&f.cal), 0);
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, buf, sizeof buf, &w), DHPSF_ERR_CAL_RANGE);
    f.th[3] -= 0.01f;
    /* an invalid table: the validation error */
    f.z[5] = f.z[4];
    assert_int_equal(dhpsf_calib_blob_size(&f.cal), 0);
    assert_int_equal(dhpsf_calib_blob_write(&f.cal, buf, sizeof buf, &w), DHPSF_ERR_CAL_MONOTONE);
}

/* Every prefix of a valid blob is truncated, for both readers; nothing
 * past len is read (the prefix is copied into its own exact-size block, so
 * valgrind or ASan would see an over-read). */
static void test_every_truncation(void **state)
{
    fixture f;
    dhpsf_calib_buf *buf = (dhpsf_calib_buf *)tu_xmalloc(sizeof *buf);
    dhpsf_calib view;
    size_t len, k;
    unsigned char *b;
    int single;
    (void)state;
    for (single = 0; single < 2; single++) {
        if (single) make_single(&f, 9); else make_rgb(&f, 9);
        b = blob_of(&f.cal, &len, 0);
        for (k = 0; k < len; k++) {
            unsigned char *p = (unsigned char *)tu_xmalloc(k ? k : 1);
            memcpy(p, b, k);
            memset(&view, 0x5A, sizeof view);
            assert_int_equal(dhpsf_calib_blob_view(p, k, &view), DHPSF_ERR_CAL_TRUNCATED);
            assert_true(all_zero(&view, sizeof view));
            assert_int_equal(dhpsf_calib_blob_load(p, k, buf), DHPSF_ERR_CAL_TRUNCATED);
            assert_true(all_zero(&buf->cal, sizeof buf->cal));
            free(p);
        }
        assert_int_equal(dhpsf_calib_blob_view(b, len, &view), DHPSF_OK);
        free(b);
    }
    free(buf);
}

/* Every single-bit flip anywhere in the blob is detected by both readers. */
static void test_every_bit_flip(void **state)
{
    fixture f;
    dhpsf_calib_buf *buf = (dhpsf_calib_buf *)tu_xmalloc(sizeof *buf);
    dhpsf_calib view;
    size_t len, k;
    unsigned char *b;
    int bit, single, crc_errors = 0, flips = 0;
    (void)state;
    for (single = 0; single < 2; single++) {
        if (single) make_single(&f, 21); else make_rgb(&f, 25);
        b = blob_of(&f.cal, &len, 0);
        for (k = 0; k < len; k++)
            for (bit = 0; bit < 8; bit++) {
                dhpsf_err e1, e2;
                b[k] ^= (unsigned char)(1u << bit);
                e1 = dhpsf_calib_blob_view(b, len, &view);
                e2 = dhpsf_calib_blob_load(b, len, buf);
                b[k] ^= (unsigned char)(1u << bit);
                assert_true(e1 < 0);
                assert_int_equal(e1, e2);
                assert_true(all_zero(&view, sizeof view));
                crc_errors += e1 == DHPSF_CALIB_BLOB_ERR_CRC;
                flips++;
            }
        assert_int_equal(dhpsf_calib_blob_view(b, len, &view), DHPSF_OK);
        free(b);
    }
    print_message("%d single-bit flips: all rejected, %d by the CRC\n", flips, crc_errors);
    /* only the magic, version, header-size and size fields are checked before the CRC */
    assert_true(crc_errors > flips - 12 * 8 * 2);
    free(buf);
}

/* dhpsf_calib_load tells the forms apart by the magic: a blob gives what
 * the blob loader gives, text what the parser gives (with its line), and a
 * blob that is broken is reported as a blob, not parsed as text. */
static void test_load_either_form(void **state)
{
    fixture f;
    dhpsf_calib_buf *buf = (dhpsf_calib_buf *)tu_xmalloc(sizeof *buf);
    dhpsf_calib_buf *ref = (dhpsf_calib_buf *)tu_xmalloc(sizeof *ref);
    static const char bad_text[] = "dhpsf-calibration 1\nsigma_px 2\nsigma_px 2\n";
    size_t len, tlen;
    unsigned char *b;
    char *t;
    int line = -1;
    (void)state;
    make_rgb(&f, 25);
    b = blob_of(&f.cal, &len, 0);
    assert_int_equal(dhpsf_calib_load(b, len, buf, &line), DHPSF_OK);
    assert_int_equal(line, 0);
    assert_int_equal(dhpsf_calib_blob_load(b, len, ref), DHPSF_OK);
    assert_same_calib(&buf->cal, &ref->cal);
    assert_ptr_equal(buf->cal.z_mm, buf->z_mm);
    tlen = (size_t)dhpsf_calib_format(&ref->cal, NULL, 0);
    t = (char *)tu_xmalloc(tlen + 1);
    assert_int_equal(dhpsf_calib_format(&ref->cal, t, tlen + 1), (int)tlen);
    line = -1;
    assert_int_equal(dhpsf_calib_load(t, tlen, buf, &line), DHPSF_OK);
    assert_int_equal(line, 0);
    assert_same_calib(&buf->cal, &ref->cal);
    /* text errors keep their line; the line pointer may be NULL */
    assert_int_equal(dhpsf_calib_load(bad_text, sizeof bad_text - 1, buf, &line), DHPSF_ERR_CAL_SYNTAX);
    assert_int_equal(line, 3);
    assert_int_equal(dhpsf_calib_load(bad_text, sizeof bad_text - 1, buf, NULL), DHPSF_ERR_CAL_SYNTAX);
    /* a corrupted blob is a CRC error, not a text syntax error */
    b[DHPSF_CALIB_BLOB_HEADER_BYTES] ^= 1;
    line = -1;
    assert_int_equal(dhpsf_calib_load(b, len, buf, &line), DHPSF_CALIB_BLOB_ERR_CRC);
    assert_int_equal(line, 0);
    assert_int_equal(dhpsf_calib_load(NULL, 10, buf, &line), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_load(t, tlen, NULL, &line), DHPSF_ERR_ARG);
    free(t);
    free(b);
    free(ref);
    free(buf);
}

/* A view at an odd address is refused; the loader copies from anywhere. */
static void test_misaligned(void **state)
{
    fixture f;
    dhpsf_calib_buf *buf = (dhpsf_calib_buf *)tu_xmalloc(sizeof *buf);
    dhpsf_calib view, ref;
    size_t len;
    unsigned char *b, *space;
    int off;
    (void)state;
    make_rgb(&f, 25);
    b = blob_of(&f.cal, &len, 0);
    assert_int_equal(dhpsf_calib_blob_view(b, len, &ref), DHPSF_OK);
    space = (unsigned char *)tu_xmalloc(len + 8);
    for (off = 0; off < 8; off++) {
        memcpy(space + off, b, len);
        assert_int_equal(dhpsf_calib_blob_view(space + off, len, &view), off % 4 ? DHPSF_ERR_ALIGN : DHPSF_OK);
        if (off % 4) assert_true(all_zero(&view, sizeof view));
        else assert_same_calib(&view, &ref);
        assert_int_equal(dhpsf_calib_blob_load(space + off, len, buf), DHPSF_OK);
        assert_same_calib(&buf->cal, &ref);
    }
    free(space);
    free(b);
    free(buf);
}

/* Flash padding after the blob is ignored; the declared size counts. */
static void test_trailing_padding(void **state)
{
    fixture f;
    dhpsf_calib view;
    size_t len;
    unsigned char *b;
    (void)state;
    make_single(&f, 21);
    b = blob_of(&f.cal, &len, 64);
    memset(b + len, 0xFF, 64);
    assert_int_equal(dhpsf_calib_blob_view(b, len + 64, &view), DHPSF_OK);
    assert_int_equal(view.n, 21);
    free(b);
}

/* Each header check has its own code; fields after the CRC's reach are
 * edited with the CRC recomputed, so the check behind it is what answers. */
static void test_header_errors(void **state)
{
    fixture f;
    dhpsf_calib view;
    dhpsf_calib_buf *buf = (dhpsf_calib_buf *)tu_xmalloc(sizeof *buf);
    size_t len;
    unsigned char *b, *c;
    (void)state;
    make_rgb(&f, 25);
    b = blob_of(&f.cal, &len, 0);
    c = (unsigned char *)tu_xmalloc(len);
#define EDIT(stmt, fix, code)                                              \
    do {                                                                   \
        memcpy(c, b, len);                                                 \
        stmt;                                                              \
        if (fix) fix_crc(c, len);                                          \
        assert_int_equal(dhpsf_calib_blob_view(c, len, &view), (code));    \
        assert_int_equal(dhpsf_calib_blob_load(c, len, buf), (code));      \
    } while (0)
    assert_int_equal(dhpsf_calib_blob_view(NULL, len, &view), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_blob_view(b, len, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_blob_load(b, len, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_calib_blob_load(NULL, len, buf), DHPSF_ERR_ARG);
    EDIT(c[0] = 'X', 0, DHPSF_ERR_CAL_VERSION);                 /* magic */
    EDIT(c[4] = 2, 1, DHPSF_ERR_CAL_VERSION);                   /* a newer version */
    EDIT(c[6] = 76, 1, DHPSF_ERR_CAL_VERSION);                  /* header size */
    EDIT(put_le32(c + 8, (uint32_t)len + 4), 0, DHPSF_ERR_CAL_TRUNCATED);
    EDIT(put_le32(c + 8, 99), 0, DHPSF_ERR_CAL_RANGE);           /* below the smallest blob */
    EDIT(put_le32(c + 8, 0xFFFFFFF0u), 0, DHPSF_ERR_CAL_RANGE);  /* no overflow of len checks */
    EDIT(put_le32(c + 8, (uint32_t)len - 2), 0, DHPSF_ERR_CAL_RANGE); /* not a multiple of 4 */
    EDIT(c[100] ^= 1, 0, DHPSF_CALIB_BLOB_ERR_CRC);              /* CRC mismatch */
    EDIT(c[18] = 1, 1, DHPSF_ERR_CAL_VERSION);                  /* unknown flag */
    EDIT(put_le32(c + 12, 24), 1, DHPSF_ERR_CAL_RANGE);          /* n disagrees with the size */
    EDIT(put_le32(c + 12, 100000), 1, DHPSF_ERR_CAL_RANGE);
    EDIT(c[16] = 2, 1, DHPSF_ERR_CAL_RANGE);                    /* channels */
    EDIT(c[68] = 3, 1, DHPSF_ERR_CAL_RANGE);                    /* arrays vs channels */
    /* then dhpsf_calib_validate: */
    EDIT(put_le32(c + 28, 0x7FC00000u), 1, DHPSF_ERR_CAL_NONFINITE);   /* sigma NaN */
    EDIT(put_le32(c + 28, 0x42C80000u), 1, DHPSF_ERR_CAL_RANGE);       /* sigma 100 */
    EDIT(memcpy(c + 72 + 4, c + 72, 4), 1, DHPSF_ERR_CAL_MONOTONE);    /* z[1] = z[0] */
    EDIT(put_le32(c + 20, 100), 1, DHPSF_ERR_CAL_RANGE);               /* tile 100 */
#undef EDIT
    free(c);
    free(b);
    free(buf);
}

/* The layout is frozen: a 2-sample table against its exact bytes. */
static void test_golden_layout(void **state)
{
    static const float z[2] = {950.0f, 1050.0f}, th[2] = {5.0f, 175.0f}, p[2] = {6.5f, 7.5f};
    static const unsigned char golden[100] = {
        'D', 'H', 'P', 'C', 1, 0, 72, 0, 100, 0, 0, 0,   /* magic, version 1, header 72, total 100 */
        2, 0, 0, 0, 1, 0, 0, 0,                          /* n 2, channels 1, flags 0 */
        128, 0, 0, 0, 4, 0, 0, 0,                        /* tile 128, q 4 */
        0x66, 0x66, 0xA6, 0x3F,                          /* sigma 1.3 */
        0x00, 0x00, 0xA0, 0x40, 0x00, 0x00, 0x2F, 0x43,  /* theta 5 .. 175 */
        0x00, 0x00, 0xD0, 0x40, 0x00, 0x00, 0xF0, 0x40,  /* p 6.5 .. 7.5 */
        0x00, 0x00, 0xB0, 0x40, 0x00, 0x00, 0x08, 0x41,  /* annulus 5.5 .. 8.5 */
        0x00, 0x00, 0x80, 0x3F,                          /* smooth 1 */
        0x00, 0x00, 0x04, 0x42,                          /* wiener_snr 33 */
        0x00, 0x00, 0xC0, 0x40,                          /* conf_min 6 */
        3, 0, 0, 0,                                      /* 3 arrays */
        0x00, 0x80, 0x6D, 0x44, 0x00, 0x40, 0x83, 0x44,  /* z */
        0x00, 0x00, 0xA0, 0x40, 0x00, 0x00, 0x2F, 0x43,  /* theta */
        0x00, 0x00, 0xD0, 0x40, 0x00, 0x00, 0xF0, 0x40,  /* p */
        0, 0, 0, 0};                                     /* CRC, filled below */
    unsigned char ref[100], out[100];
    dhpsf_calib cal;
    size_t w;
    uint32_t crc;
    (void)state;
    memset(&cal, 0, sizeof cal);
    cal.n = 2; cal.z_mm = z; cal.theta_deg = th; cal.p_px = p;
    cal.sigma_px = 1.3f; cal.theta_min_deg = 5.0f; cal.theta_max_deg = 175.0f;
    cal.p_min_px = 6.5f; cal.p_max_px = 7.5f; cal.tile = 128; cal.q = 4;
    cal.annulus_lo_px = 5.5f; cal.annulus_hi_px = 8.5f; cal.smooth_px = 1.0f;
    cal.wiener_snr = 33.0f; cal.conf_min = 6.0f; cal.channels = 1;
    memcpy(ref, golden, sizeof ref);
    crc = dhpsf_calib_blob_crc32(ref, 96);
    put_le32(ref + 96, crc);
    assert_int_equal(dhpsf_calib_blob_write(&cal, out, sizeof out, &w), DHPSF_OK);
    assert_int_equal(w, 100);
    assert_memory_equal(out, ref, 100);
    assert_int_equal(crc, 0xF3EC3BE1u); /* zlib.crc32 of the 96 bytes */
}

/* Same lookups and the same processed frame, bit for bit, from each form.
 * 16-bit samples: the input type both the float and the fixed build take. */
static void process(const dhpsf_calib *cal, const uint16_t *const planes[3], int w, int h, tu_capture *cap)
{
    dhpsf_config cfg = tu_config(w, 0, 0);
    tu_ws ws;
    dhpsf_ctx *ctx;
    dhpsf_grid g;
    dhpsf_sink sink;
    dhpsf_band band;
    dhpsf_err e = DHPSF_OK;
    int c;
    cfg.planes = 3;
    ctx = tu_ctx_new(&ws, &cfg, cal, &e);
    assert_int_equal(e, DHPSF_OK);
    assert_non_null(ctx);
    assert_int_equal(dhpsf_grid_for(ctx, h, &g), DHPSF_OK);
    tu_capture_init(cap, w, h, 3, g.cols, g.rows);
    tu_capture_sink(cap, &sink);
    memset(&band, 0, sizeof band);
    band.width = w;
    band.rows = h;
    band.planes = 3;
    band.type = DHPSF_SAMPLE_U16;
    for (c = 0; c < 3; c++) band.plane[c] = planes[c];
    band.pixel_stride = 1;
    band.row_stride = (size_t)w * sizeof(uint16_t);
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_true(tu_capture_complete(cap, 0));
    tu_ws_free(&ws);
}

static void test_same_results(void **state)
{
    enum { W = 256, H = 256 };
    fixture f;
    dhpsf_calib_buf *text = (dhpsf_calib_buf *)tu_xmalloc(sizeof *text);
    dhpsf_calib_buf *loaded = (dhpsf_calib_buf *)tu_xmalloc(sizeof *loaded);
    const dhpsf_calib *forms[3];
    dhpsf_calib view;
    tu_capture cap[3];
    float *src = tu_image(W, H), *pl[3];
    uint16_t *q[3];
    const uint16_t *cpl[3];
    size_t len;
    unsigned char *b;
    int c, k, i, valid = 0;
    (void)state;
    make_rgb(&f, 25);
    via_text(&f.cal, text);
    b = blob_of(&text->cal, &len, 0);
    assert_int_equal(dhpsf_calib_blob_view(b, len, &view), DHPSF_OK);
    assert_int_equal(dhpsf_calib_blob_load(b, len, loaded), DHPSF_OK);
    forms[0] = &text->cal;
    forms[1] = &view;
    forms[2] = &loaded->cal;
    /* θ sweep over [0, 180) and past both ends, z sweep per channel */
    for (i = -400; i <= 2200; i++) {
        float th = (float)i * 0.0913f, z0, z, p0, p;
        z0 = dhpsf_calib_z(forms[0], th, &p0);
        for (k = 1; k < 3; k++) {
            z = dhpsf_calib_z(forms[k], th, &p);
            assert_memory_equal(&z, &z0, sizeof z);
            assert_memory_equal(&p, &p0, sizeof p);
        }
        valid += z0 == z0;
    }
    assert_true(valid > 1000);
    for (i = 0; i <= 500; i++) {
        float zq = 930.0f + 0.29f * (float)i;
        for (c = 0; c < 3; c++) {
            float t0 = 0, p0 = 0, t, p;
            dhpsf_err e0 = dhpsf_calib_at_z(forms[0], c, zq, &t0, &p0);
            for (k = 1; k < 3; k++) {
                t = p = 0;
                assert_int_equal(dhpsf_calib_at_z(forms[k], c, zq, &t, &p), e0);
                assert_memory_equal(&t, &t0, sizeof t);
                assert_memory_equal(&p, &p0, sizeof p);
            }
        }
    }
    /* a frame: textured planes coded with each colour's pair at 1000 mm */
    tu_texture_leaves(src, W, H, 10.0f, 240.0f, 777);
    for (c = 0; c < 3; c++) {
        float th, p;
        pl[c] = tu_image(W, H);
        assert_int_equal(dhpsf_calib_at_z(&f.cal, c, 1000.0f, &th, &p), DHPSF_OK);
        tu_render_pair(src, pl[c], W, H, th, p, 1.27);
        q[c] = (uint16_t *)tu_xmalloc((size_t)W * H * sizeof(uint16_t));
        for (i = 0; i < W * H; i++) q[c][i] = (uint16_t)lrintf(100.0f * pl[c][i]);
        cpl[c] = q[c];
    }
    for (k = 0; k < 3; k++) process(forms[k], cpl, W, H, &cap[k]);
    for (k = 1; k < 3; k++) {
        assert_memory_equal(cap[k].depth, cap[0].depth, (size_t)W * H * sizeof(float));
        assert_memory_equal(cap[k].conf, cap[0].conf, (size_t)W * H * sizeof(float));
        for (c = 0; c < 3; c++)
            assert_memory_equal(cap[k].restored[c], cap[0].restored[c], (size_t)W * H * sizeof(float));
        assert_memory_equal(cap[k].tiles, cap[0].tiles,
                            (size_t)cap[0].grid_cols * (size_t)cap[0].grid_rows * sizeof(dhpsf_tile));
    }
    {
        int n = 0, ok = 0;
        for (i = 0; i < W * H; i++) {
            n += cap[0].depth[i] == cap[0].depth[i];
            ok += fabsf(cap[0].depth[i] - 1000.0f) < 5.0f;
        }
        print_message("depth valid at %d of %d pixels, %d within 5 mm of 1000 mm\n", n, W * H, ok);
        assert_true(ok > 0);
    }
    for (k = 0; k < 3; k++) tu_capture_free(&cap[k]);
    for (c = 0; c < 3; c++) {
        free(pl[c]);
        free(q[c]);
    }
    free(src);
    free(b);
    free(text);
    free(loaded);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc32_reference),
        cmocka_unit_test(test_roundtrip_rgb),
        cmocka_unit_test(test_roundtrip_single),
        cmocka_unit_test(test_max_and_channels0),
        cmocka_unit_test(test_write_errors),
        cmocka_unit_test(test_every_truncation),
        cmocka_unit_test(test_every_bit_flip),
        cmocka_unit_test(test_misaligned),
        cmocka_unit_test(test_load_either_form),
        cmocka_unit_test(test_trailing_padding),
        cmocka_unit_test(test_header_errors),
        cmocka_unit_test(test_golden_layout),
        cmocka_unit_test(test_same_results),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
