/* dhpsf_config_check and dhpsf_calib_check name what they reject: the
 * member as spelled in the header, the sample index, whether it is a
 * calibration member or a default; the code is the one dhpsf_config_resolve
 * (and dhpsf_init) returns; cfg is left untouched. */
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

static void expect(const dhpsf_config *cfg, const dhpsf_calib *cal, dhpsf_err code, const char *field, int index,
                   int calib, int defaulted)
{
    dhpsf_problem why;
    dhpsf_config before = *cfg, r = *cfg;
    dhpsf_err e = dhpsf_config_check(cfg, cal, &why);
    assert_int_equal(e, code);
    assert_memory_equal(&before, cfg, sizeof before);          /* not modified */
    assert_int_equal(dhpsf_config_resolve(&r, cal), code);     /* the same verdict */
    if (!field) {
        assert_null(why.field);
        return;
    }
    assert_non_null(why.field);
    assert_string_equal(why.field, field);
    assert_int_equal(why.index, index);
    assert_int_equal(why.calib, calib);
    assert_int_equal(why.defaulted, defaulted);
    assert_non_null(why.rule);
    assert_true(strlen(why.rule) > 3);
}

static void test_config_fields(void **state)
{
    tu_calib c;
    dhpsf_config cfg;
    (void)state;
    tu_calib_default(&c);

    cfg = tu_config(512, 128, 4);
    expect(&cfg, &c.cal, DHPSF_OK, NULL, -1, 0, 0);
    cfg.tile_w = 48;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "tile_w", -1, 0, 0);
    cfg = tu_config(512, 128, 4);
    cfg.tile_h = 2048;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "tile_h", -1, 0, 0);
    cfg = tu_config(512, 128, 1);
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "q", -1, 0, 0);
    cfg.depth_only = 1;
    expect(&cfg, &c.cal, DHPSF_OK, NULL, -1, 0, 0);
    cfg = tu_config(512, 128, 4);
    cfg.planes = 2;
    expect(&cfg, &c.cal, DHPSF_ERR_FORMAT, "planes", -1, 0, 0);
    cfg = tu_config(100, 128, 4);
    expect(&cfg, &c.cal, DHPSF_ERR_FRAME_SIZE, "width", -1, 0, 0);
    cfg = tu_config(512, 128, 4);
    cfg.median = 4;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "median", -1, 0, 0);
    cfg = tu_config(512, 128, 4);
    cfg.wiener_snr = 0.5f;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "wiener_snr", -1, 0, 0);
    cfg = tu_config(512, 128, 4);
    cfg.annulus_lo_px = 5.0f;
    cfg.annulus_hi_px = 40.0f;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "annulus_hi_px", -1, 0, 0);
    /* the default annulus (1.15 * p_max = 8.6 px) does not fit a 32 tile */
    cfg = tu_config(512, 32, 4);
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "annulus_hi_px", -1, 0, 1);
    cfg = tu_config(512, 128, 4);
    cfg.peak = 7;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "peak", -1, 0, 0);
    assert_int_equal(dhpsf_config_check(NULL, &c.cal, NULL), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_config_check(&cfg, NULL, NULL), DHPSF_ERR_ARG);
}

static void test_calib_fields(void **state)
{
    tu_calib c;
    dhpsf_config cfg = tu_config(512, 128, 4);
    dhpsf_problem why;
    (void)state;

    tu_calib_default(&c);
    assert_int_equal(dhpsf_calib_check(&c.cal, &why), DHPSF_OK);
    assert_null(why.field);

    c.p[3] = 0.0f;
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_RANGE, "p_px", 3, 1, 0);
    assert_int_equal(dhpsf_calib_check(&c.cal, &why), DHPSF_ERR_CAL_RANGE);
    assert_string_equal(why.field, "p_px");
    assert_int_equal(why.index, 3);
    assert_int_equal(dhpsf_calib_validate(&c.cal), DHPSF_ERR_CAL_RANGE);

    tu_calib_default(&c);
    c.z[5] = c.z[4];
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_MONOTONE, "z_mm", 5, 1, 0);

    tu_calib_default(&c);
    c.theta[7] = NAN;
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_NONFINITE, "theta_deg", 7, 1, 0);

    tu_calib_default(&c);
    c.theta[8] = c.theta[7];
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_MONOTONE, "theta_deg", 8, 1, 0);

    tu_calib_default(&c);
    c.cal.sigma_px = 100.0f;
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_RANGE, "sigma_px", -1, 1, 0);

    tu_calib_default(&c);
    c.cal.theta_max_deg = c.cal.theta_min_deg;
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_RANGE, "theta_max_deg", -1, 1, 0);

    tu_calib_default(&c);
    c.cal.tile = 100;
    expect(&cfg, &c.cal, DHPSF_ERR_CAL_RANGE, "tile", -1, 1, 0);

    tu_calib_default(&c);
    c.cal.channels = 3;
    c.cal.theta_ch[0] = c.cal.theta_ch[1] = c.cal.theta_ch[2] = c.theta;
    c.cal.p_ch[0] = c.cal.p_ch[2] = c.p;
    c.cal.p_ch[1] = NULL;
    expect(&cfg, &c.cal, DHPSF_ERR_ARG, "p_ch[1]", -1, 1, 0);

    assert_int_equal(dhpsf_calib_check(NULL, &why), DHPSF_ERR_ARG);
    assert_string_equal(why.field, "calib");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_config_fields),
        cmocka_unit_test(test_calib_fields),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
