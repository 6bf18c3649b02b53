/* libFuzzer harness: dhpsf_calib_blob_view and dhpsf_calib_blob_load on
 * arbitrary bytes, as given (aligned), at an odd address, and once more with
 * the size field and CRC repaired so that the mutations reach the checks
 * behind the CRC (counts, layout, dhpsf_calib_validate). Both readers must
 * agree; an accepted blob must write back to the same bytes, and its text
 * form must round-trip. */
#include <stddef.h>
#include <stdint.h>
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static dhpsf_calib_buf lbuf, tbuf;
static unsigned char out[DHPSF_CALIB_BLOB_MAX_BYTES];

static void check(const unsigned char *b, size_t len)
{
    static unsigned char odd[DHPSF_CALIB_BLOB_MAX_BYTES + 64 + 1];
    dhpsf_calib view, view2;
    dhpsf_err ev, el, eo;
    size_t total, w;
    ev = dhpsf_calib_blob_view(b, len, &view);
    el = dhpsf_calib_blob_load(b, len, &lbuf);
    if (ev != el) fuzz_fail("view and load disagree");
    if (ev != DHPSF_OK) {
        if (!fuzz_is_error_code(ev)) fuzz_fail("unknown error code");
        if (!fuzz_all_zero(&view, sizeof view) || !fuzz_all_zero(&lbuf.cal, sizeof lbuf.cal))
            fuzz_fail("failed read left a view");
    }
    /* at an odd address: the same answer, except that the view refuses */
    if (len <= sizeof odd - 1) {
        memcpy(odd + 1, b, len);
        eo = dhpsf_calib_blob_view(odd + 1, len, &view2);
        if (!(eo == el || (eo == DHPSF_ERR_ALIGN && (el == DHPSF_OK || el <= DHPSF_ERR_CAL_NONFINITE))))
            fuzz_fail("misaligned view");
        if (dhpsf_calib_blob_load(odd + 1, len, &tbuf) != el) fuzz_fail("misaligned load");
    }
    if (ev != DHPSF_OK) return;
    fuzz_assert_same(&view, &lbuf.cal, 0, "view vs load");
    fuzz_lookups(&view);
    total = dhpsf_calib_blob_size(&view);
    if (total == 0 || total > len) fuzz_fail("blob size of an accepted blob");
    if (dhpsf_calib_blob_write(&view, out, sizeof out, &w) != DHPSF_OK || w != total) fuzz_fail("write back");
    if (memcmp(out, b, total) != 0) fuzz_fail("write back gives other bytes");
    fuzz_text_roundtrip(&view, &tbuf);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static unsigned char fixed[DHPSF_CALIB_BLOB_MAX_BYTES];
    size_t n;
    check(data, size);
    /* repaired: declared size = the input (rounded down to 4), CRC recomputed */
    n = size & ~(size_t)3;
    if (n > sizeof fixed) n = sizeof fixed;
    if (n >= 100) {
        uint32_t crc;
        memcpy(fixed, data, n);
        fixed[8] = (unsigned char)n; fixed[9] = (unsigned char)(n >> 8);
        fixed[10] = (unsigned char)(n >> 16); fixed[11] = (unsigned char)(n >> 24);
        crc = dhpsf_calib_blob_crc32(fixed, n - 4);
        fixed[n - 4] = (unsigned char)crc; fixed[n - 3] = (unsigned char)(crc >> 8);
        fixed[n - 2] = (unsigned char)(crc >> 16); fixed[n - 1] = (unsigned char)(crc >> 24);
        check(fixed, n);
    }
    return 0;
}
