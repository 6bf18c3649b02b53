/* libFuzzer harness: dhpsf_calib_parse on arbitrary bytes (not NUL
 * terminated; libFuzzer's buffer is exactly `size` bytes, so ASan sees any
 * over-read). A parse either fails with a documented code and a zeroed view,
 * or gives a calibration that validates, survives lookups, round-trips
 * through the text writer and through the blob (view and load) bit for bit. */
#include <stddef.h>
#include <stdint.h>
#include "fuzz_common.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static dhpsf_calib_buf a, b;
    static unsigned char blob[DHPSF_CALIB_BLOB_MAX_BYTES];
    dhpsf_calib view;
    size_t bsize, w;
    int line = -1;
    dhpsf_err e = dhpsf_calib_parse((const char *)data, size, &a, &line);
    if (e != DHPSF_OK) {
        if (!fuzz_is_error_code(e)) fuzz_fail("parse returned an unknown code");
        if (!fuzz_all_zero(&a.cal, sizeof a.cal)) fuzz_fail("failed parse left a view");
        if (line < 0) fuzz_fail("line not set");
        return 0;
    }
    if (line != 0) fuzz_fail("line set on success");
    if (dhpsf_calib_validate(&a.cal) != DHPSF_OK) fuzz_fail("parsed table does not validate");
    fuzz_lookups(&a.cal);
    fuzz_text_roundtrip(&a.cal, &b);

    bsize = dhpsf_calib_blob_size(&a.cal);
    if (bsize == 0 || bsize > sizeof blob) fuzz_fail("blob size of a parsed table");
    if (dhpsf_calib_blob_write(&a.cal, blob, bsize - 1, &w) != DHPSF_ERR_SIZE) fuzz_fail("blob into a short buffer");
    if (dhpsf_calib_blob_write(&a.cal, blob, bsize, &w) != DHPSF_OK || w != bsize) fuzz_fail("blob write");
    if (dhpsf_calib_blob_view(blob, bsize, &view) != DHPSF_OK) fuzz_fail("view of a written blob");
    fuzz_assert_same(&a.cal, &view, 0, "text -> blob view");
    if (dhpsf_calib_blob_load(blob, bsize, &b) != DHPSF_OK) fuzz_fail("load of a written blob");
    fuzz_assert_same(&a.cal, &b.cal, 0, "text -> blob load");
    return 0;
}
