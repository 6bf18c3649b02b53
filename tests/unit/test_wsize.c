/* dhpsf_workspace_size on configurations whose workspace does not fit a
 * 32-bit size_t: the size is a sum of buffer sizes, and on armhf (make
 * check-cross runs this under qemu-arm) the sum must not wrap. Width 65536,
 * tile 1024x1024, RGB, 64 workers, annulus 5-200 px, smoothing 16, q 2, 4, 8:
 * dhpsf_config_check accepts them, and the true sizes (this test on 64 bits)
 * are 5.2, 5.5 and 6.5 GB (the fixed build: 4.9, 5.2, 6.2 GB without the
 * vector transforms, e.g. armhf; with them, aarch64 and x86-64 with SSE4.1,
 * about 0.3 GB more: their plans' column blocks, 4.2 MB a worker at M = 1024;
 * the spare slots and longer input ring of more than one worker included,
 * stream.c "batches"). With a 32-bit size_t the query must say 0
 * (impossible, as for a bad configuration: dhpsf.h), not a wrapped size
 * that dhpsf_init would then accept and write past. With a 64-bit size_t it must be at least the sum of
 * the buffers every such context needs, computed here in uint64_t. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "fft.h"
#include "testutil.h"

/* A lower bound of the workspace of cfg (restoration on), from the buffers it
 * cannot do without; samples are 4 bytes in both builds (float, int32), a
 * complex spectrum value 8:
 *   the input ring and the restoration's overlap-add accumulator: each
 *     planes x tile_h rows of the frame width;
 *   per worker: one tile of samples and its half spectrum (tile_h x (tile_w/2 + 1));
 *   the half spectrum of every inner depth tile of a grid row (the restoration
 *     reuses them): (width - tile_w) / (tile_w / q) + 1 of them. */
static uint64_t lower_bound(const dhpsf_config *c)
{
    const uint64_t m = (uint64_t)c->tile_h, n = (uint64_t)c->tile_w, w = (uint64_t)c->width;
    const uint64_t spectrum = m * (n / 2 + 1) * 8, step = n / (uint64_t)c->q;
    const uint64_t inner = (w - n) / step + 1;
    return 2 * (uint64_t)c->planes * m * w * 4 + (uint64_t)c->workers * (m * n * 4 + spectrum) + inner * spectrum;
}

static dhpsf_config big_config(int q)
{
    dhpsf_config c = tu_config(65536, 1024, q);
    c.planes = 3;
    c.workers = 64;
    c.annulus_lo_px = 5.0f;
    c.annulus_hi_px = 200.0f;
    c.smooth_px = 16.0f;
    return c;
}

/* over_4g: the workspace needs more than 4 GiB (this test checks that on a
 * 64-bit size_t). There, a 32-bit size_t must give 0; every other answer must
 * be at least the bound. Returns 1 (after saying why) when the answer is wrong:
 * the callers check every configuration before failing. */
static int check_size(const char *what, const dhpsf_config *cfg, const dhpsf_calib *cal, int over_4g)
{
    const uint64_t lb = lower_bound(cfg);
    const size_t got = dhpsf_workspace_size(cfg, cal);
    const uint64_t got64 = got;   /* (a separate variable: no "always false" warning on 32 bits) */
    print_message("%s: dhpsf_workspace_size %llu bytes (size_t %u bits), lower bound %llu\n", what,
                  (unsigned long long)got, (unsigned)(sizeof(size_t) * 8), (unsigned long long)lb);
    if (over_4g && sizeof(size_t) < 8) {
        if (got == 0) return 0;
        print_error("%s: %llu bytes on a %u-bit size_t: the size wrapped (it needs more than 4 GiB, at least "
                    "%llu for its buffers); it must be 0\n", what, (unsigned long long)got,
                    (unsigned)(sizeof(size_t) * 8), (unsigned long long)lb);
        return 1;
    }
    if (got64 < lb) {
        print_error("%s: %llu bytes, less than the %llu its buffers alone need\n", what, (unsigned long long)got,
                    (unsigned long long)lb);
        return 1;
    }
    /* on 64 bits: the premise of the 32-bit case holds */
    if (sizeof(size_t) >= 8 && (got64 > UINT32_MAX) != (over_4g != 0)) {
        print_error("%s: %llu bytes: expected %s 4 GiB\n", what, (unsigned long long)got, over_4g ? "over" : "under");
        return 1;
    }
    return 0;
}

static void test_size_does_not_wrap(void **state)
{
    static const int qs[3] = {2, 4, 8};
    tu_calib tc;
    int i, wrong = 0;
    (void)state;
    tu_calib_default(&tc);
    for (i = 0; i < 3; i++) {
        dhpsf_config cfg = big_config(qs[i]);
        char what[64];
        void *small;
        dhpsf_ctx *ctx = NULL;
        snprintf(what, sizeof what, "width 65536, tile 1024, RGB, 64 workers, q %d", qs[i]);
        /* a valid configuration: the size, not the values, is the problem */
        if (sizeof(size_t) >= 8) assert_int_equal(dhpsf_config_check(&cfg, &tc.cal, NULL), DHPSF_OK);
        /* measured on x86-64: float 5.18, 5.50, 6.46 GB; fixed 4.90, 5.22, 6.18 GB (before the
         * spare slots and longer ring of more than one worker: float 4.50, 5.03, 6.09; fixed
         * 4.22, under 4 GiB, 4.75, 5.81) */
        wrong += check_size(what, &cfg, &tc.cal, 1);
        /* whatever the size says, init into a small buffer refuses it */
        small = tu_xmalloc((size_t)1 << 20);
        assert_int_equal(dhpsf_init((void *)(((uintptr_t)small + 15) & ~(uintptr_t)15), ((size_t)1 << 20) - 16, &cfg,
                                    &tc.cal, &ctx),
                         DHPSF_ERR_SIZE);
        assert_null(ctx);
        free(small);
    }
    if (wrong) fail_msg("%d of 3 sizes wrong", wrong);
}

/* The same query on configurations that fit: a size, at least the bound. */
static void test_size_that_fits(void **state)
{
    tu_calib tc;
    dhpsf_config cfg = tu_config(4096, 256, 4);
    (void)state;
    tu_calib_default(&tc);
    cfg.planes = 3;
    cfg.workers = 8;
    assert_int_equal(check_size("width 4096, tile 256, RGB, 8 workers, q 4", &cfg, &tc.cal, 0), 0);
    cfg = big_config(4);
    cfg.width = 8192;
    cfg.workers = 4;
    assert_int_equal(check_size("width 8192, tile 1024, RGB, 4 workers, q 4", &cfg, &tc.cal, 0), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_size_does_not_wrap),
        cmocka_unit_test(test_size_that_fits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
