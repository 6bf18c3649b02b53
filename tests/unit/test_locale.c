/* The calibration text reads and writes the same under a comma-decimal
 * LC_NUMERIC (de_DE.UTF-8) as under "C": a host program that sets its
 * locale must not break the core (it once parsed with strtod). `make deps`
 * generates the locale (scripts/locale-de.sh); without it the test fails,
 * it does not skip. */
#include <locale.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "testutil.h"

static const char *const files[] = { "good.cal", "good_full.cal", "good_rgb.cal", "good_negative.cal",
                                     "good_decreasing.cal", "good_unwrapped.cal" };

static char *formatted(const dhpsf_calib *cal, int *len)
{
    int n = dhpsf_calib_format(cal, NULL, 0);
    char *out;
    assert_true(n > 0);
    out = (char *)tu_xmalloc((size_t)n + 1);
    assert_int_equal(dhpsf_calib_format(cal, out, (size_t)n + 1), n);
    *len = n;
    return out;
}

/* parse + format of every good file in the current locale */
static void parse_all(dhpsf_calib_buf *bufs, char **texts, int *lens)
{
    size_t i;
    for (i = 0; i < sizeof files / sizeof files[0]; i++) {
        size_t len;
        int line = -1;
        char *text = tu_read_file(tu_data_path(files[i]), &len);
        if (!text) fail_msg("cannot read %s", tu_data_path(files[i]));
        if (dhpsf_calib_parse(text, len, &bufs[i], &line) != DHPSF_OK)
            fail_msg("%s: does not parse under LC_NUMERIC=%s (line %d)", files[i], setlocale(LC_NUMERIC, NULL),
                     line);
        free(text);
        texts[i] = formatted(&bufs[i].cal, &lens[i]);
    }
}

static void test_comma_locale(void **state)
{
    enum { NF = sizeof files / sizeof files[0] };
    dhpsf_calib_buf *c = (dhpsf_calib_buf *)tu_xmalloc(NF * sizeof *c);
    dhpsf_calib_buf *de = (dhpsf_calib_buf *)tu_xmalloc(NF * sizeof *de);
    char *tc[NF], *tde[NF];
    int lc[NF], lde[NF];
    char *end;
    size_t i;
    (void)state;

    assert_non_null(setlocale(LC_ALL, "C"));
    parse_all(c, tc, lc);

    if (!setlocale(LC_ALL, "de_DE.UTF-8") && !setlocale(LC_ALL, "de_DE.utf8"))
        fail_msg("no de_DE.UTF-8 locale: run `make deps` (as root it generates it: scripts/locale-de.sh)");
    /* the locale is really comma-decimal: strtod stops at the point */
    assert_true(strtod("1.5", &end) == 1.0);
    assert_int_equal(*end, '.');

    parse_all(de, tde, lde);
    for (i = 0; i < NF; i++) {
        const dhpsf_calib *a = &c[i].cal, *b = &de[i].cal;
        int k, ch;
        assert_int_equal(a->n, b->n);
        assert_memory_equal(a->z_mm, b->z_mm, (size_t)a->n * sizeof(float));
        assert_memory_equal(a->theta_deg, b->theta_deg, (size_t)a->n * sizeof(float));
        assert_memory_equal(a->p_px, b->p_px, (size_t)a->n * sizeof(float));
        assert_memory_equal(&a->sigma_px, &b->sigma_px, sizeof(float));
        assert_memory_equal(&a->conf_min, &b->conf_min, sizeof(float));
        assert_int_equal(a->channels, b->channels);
        for (ch = 0; a->channels == 3 && ch < 3; ch++)
            for (k = 0; k < a->n; k++) {
                assert_memory_equal(&a->theta_ch[ch][k], &b->theta_ch[ch][k], sizeof(float));
                assert_memory_equal(&a->p_ch[ch][k], &b->p_ch[ch][k], sizeof(float));
            }
        /* the writer uses '.' whatever the locale, and the same digits */
        assert_int_equal(lc[i], lde[i]);
        assert_string_equal(tc[i], tde[i]);
        free(tc[i]);
        free(tde[i]);
    }
    setlocale(LC_ALL, "C");
    free(c);
    free(de);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_comma_locale),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
