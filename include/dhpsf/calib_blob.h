/*
 * dhpsf — the calibration as a versioned binary blob, for firmware that has
 * no file system (link the blob, or map it from flash) or no text parser.
 *
 * The layout is docs/calibration-blob.md: magic "DHPC", version 1, fixed
 * little-endian, a 72-byte header holding every scalar field of dhpsf_calib,
 * then 3 (one table) or 7 (per-colour tables) arrays of n float32 values,
 * then a CRC-32 of every byte before it. Every offset is a multiple of 4.
 *
 * Like the rest of the core: no allocation, no stdio, no global state; every
 * function only reads [blob, blob + len) and writes the caller's memory.
 */
#ifndef DHPSF_CALIB_BLOB_H
#define DHPSF_CALIB_BLOB_H

#include <stddef.h>
#include <stdint.h>
#include "dhpsf/dhpsf.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DHPSF_CALIB_BLOB_VERSION 1
#define DHPSF_CALIB_BLOB_HEADER_BYTES 72
/* The array memory of a zero-copy view must be aligned to this. */
#define DHPSF_CALIB_BLOB_ALIGN 4
/* The code a CRC mismatch returns. The core has no dedicated code yet, so
 * it is the syntax error; when one is appended to dhpsf_err, only this
 * line changes (the tests and tools use the name). */
#define DHPSF_CALIB_BLOB_ERR_CRC DHPSF_ERR_CAL_CRC
/* Largest blob version 1 allows: 7 arrays of DHPSF_CAL_MAX_SAMPLES. */
#define DHPSF_CALIB_BLOB_MAX_BYTES (DHPSF_CALIB_BLOB_HEADER_BYTES + 4 * 7 * DHPSF_CAL_MAX_SAMPLES + 4)

/*
 * Bytes the blob of `cal` takes: 72 + 4·n·(3 or 7) + 4. 0 when cal does not
 * validate (dhpsf_calib_validate), or when a per-colour calibration's depth
 * table is not bit for bit its green table (the blob stores that table once).
 */
DHPSF_API size_t dhpsf_calib_blob_size(const dhpsf_calib *cal);

/*
 * Writes the blob of `cal` into out[0..cap). *written (may be NULL) receives
 * the byte count (= dhpsf_calib_blob_size) on success, 0 otherwise. Any
 * alignment of out, any host byte order. channels 0 is stored as 1, which is
 * how the text format reads it back. Errors: DHPSF_ERR_ARG (NULL out, or a
 * per-colour depth table that differs from green), DHPSF_ERR_SIZE (cap too
 * small; nothing written), or the dhpsf_calib_validate error.
 */
DHPSF_API dhpsf_err dhpsf_calib_blob_write(const dhpsf_calib *cal, void *out, size_t cap, size_t *written);

/*
 * Validates the blob in blob[0..len) and fills *cal as a view INTO it: the
 * arrays are not copied, so the blob must stay in place (and unchanged) for
 * as long as cal, or any context initialised with it, is used. The scalar
 * fields are decoded into *cal. Bytes after the blob's declared size (e.g.
 * flash padding) are ignored; nothing past len is ever read.
 *
 * Checks, in this order: magic and version (DHPSF_ERR_CAL_VERSION; also for
 * unknown header size or flags), len against the declared size
 * (DHPSF_ERR_CAL_TRUNCATED), sizes and counts (DHPSF_ERR_CAL_RANGE), the CRC
 * (DHPSF_CALIB_BLOB_ERR_CRC = DHPSF_ERR_CAL_CRC), then
 * alignment of blob to DHPSF_CALIB_BLOB_ALIGN (DHPSF_ERR_ALIGN) and a
 * little-endian IEEE-754 host (DHPSF_ERR_FORMAT) — both only for the view;
 * dhpsf_calib_blob_load has neither limit — and finally every invariant of
 * dhpsf_calib_validate. On any error *cal is zeroed.
 * The view gives channels 1 or 3; with 3, theta_deg/p_px point at the green
 * arrays (the same memory as theta_ch[1]/p_ch[1]); with 1, theta_ch/p_ch
 * are NULL — exactly what dhpsf_calib_parse gives for the same table.
 */
DHPSF_API dhpsf_err dhpsf_calib_blob_view(const void *blob, size_t len, dhpsf_calib *cal);

/*
 * The copying fallback: same checks and errors as the view, except that any
 * alignment and any host byte order work; the arrays are decoded into *buf
 * and buf->cal is a view into buf (as dhpsf_calib_parse leaves it).
 */
DHPSF_API dhpsf_err dhpsf_calib_blob_load(const void *blob, size_t len, dhpsf_calib_buf *buf);

/*
 * A calibration in either form, told apart by content: a blob when the bytes
 * start with its magic "DHPC" (dhpsf_calib_blob_load), else the text format
 * (dhpsf_calib_parse). What every reader of a calibration file does after
 * reading its bytes; the bytes may be freed afterwards (buf->cal is a view
 * into buf). *line_out, when not NULL, gets the text's 1-based line of the
 * first error, 0 for a blob or an error of the whole table.
 */
DHPSF_API dhpsf_err dhpsf_calib_load(const void *data, size_t len, dhpsf_calib_buf *buf, int *line_out);

/*
 * CRC-32 of data[0..len): the IEEE 802.3 / zlib one (reflected polynomial
 * 0xEDB88320, initial value and final XOR 0xFFFFFFFF); "123456789" gives
 * 0xCBF43926. The blob stores it over every byte before the CRC field.
 */
DHPSF_API uint32_t dhpsf_calib_blob_crc32(const void *data, size_t len);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_CALIB_BLOB_H */
