/* Calibration blob (docs/calibration-blob.md): writer, validating zero-copy
 * view, copying loader, CRC-32.
 *
 * Every multi-byte field is assembled from bytes, so validation never depends
 * on the host's byte order or on the blob's alignment; only the view, which
 * hands out pointers to the float arrays in place, needs a little-endian
 * IEEE-754 host and 4-byte alignment, and says so with an error code. */
#include <string.h>
#include "dhpsf/calib_blob.h"

/* The format stores IEEE-754 binary32; a host float of another size could
 * not be decoded by memcpy. */
typedef char dhpsf_blob_float_is_32_bits[sizeof(float) == 4 ? 1 : -1];

/* Header offsets (version 1). */
enum {
    OFF_MAGIC = 0,
    OFF_VERSION = 4,      /* u16 */
    OFF_HEADER = 6,       /* u16, header bytes = 72 */
    OFF_TOTAL = 8,        /* u32, whole blob including the CRC */
    OFF_N = 12,           /* u32 */
    OFF_CHANNELS = 16,    /* u16, 1 or 3 */
    OFF_FLAGS = 18,       /* u16, 0 (reserved) */
    OFF_TILE = 20,        /* i32 */
    OFF_Q = 24,           /* i32 */
    OFF_SIGMA = 28,       /* f32 × 10 from here */
    OFF_THETA_MIN = 32,
    OFF_THETA_MAX = 36,
    OFF_P_MIN = 40,
    OFF_P_MAX = 44,
    OFF_ANN_LO = 48,
    OFF_ANN_HI = 52,
    OFF_SMOOTH = 56,
    OFF_WIENER_SNR = 60,
    OFF_CONF_MIN = 64,
    OFF_ARRAYS = 68,      /* u32, 3 or 7 */
    HEADER = DHPSF_CALIB_BLOB_HEADER_BYTES
};

static const unsigned char magic[4] = {'D', 'H', 'P', 'C'};

/* ------------------------------------------------------------- CRC-32 */

/* Half-byte table: 64 bytes of flash instead of 1 KiB, two lookups a byte. */
static const uint32_t crc_nibble[16] = {
    0x00000000u, 0x1DB71064u, 0x3B6E20C8u, 0x26D930ACu, 0x76DC4190u, 0x6B6B51F4u,
    0x4DB26158u, 0x5005713Cu, 0xEDB88320u, 0xF00F9344u, 0xD6D6A3E8u, 0xCB61B38Cu,
    0x9B64C2B0u, 0x86D3D2D4u, 0xA00AE278u, 0xBDBDF21Cu};

uint32_t dhpsf_calib_blob_crc32(const void *data, size_t len)
{
    const unsigned char *p = (const unsigned char *)data;
    uint32_t c = 0xFFFFFFFFu;
    size_t i;
    if (!p) return 0;
    for (i = 0; i < len; i++) {
        c ^= p[i];
        c = (c >> 4) ^ crc_nibble[c & 15u];
        c = (c >> 4) ^ crc_nibble[c & 15u];
    }
    return c ^ 0xFFFFFFFFu;
}

/* ------------------------------------------------------- byte helpers */

static uint32_t get_u16(const unsigned char *b) { return (uint32_t)b[0] | (uint32_t)b[1] << 8; }
static uint32_t get_u32(const unsigned char *b)
{
    return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}
static float get_f32(const unsigned char *b)
{
    uint32_t u = get_u32(b);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static int32_t get_i32(const unsigned char *b)
{
    uint32_t u = get_u32(b);
    int32_t v;
    memcpy(&v, &u, sizeof v);   /* two's complement on every target we build for */
    return v;
}
static void put_u16(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)(v & 0xFFu);
    b[1] = (unsigned char)((v >> 8) & 0xFFu);
}
static void put_u32(unsigned char *b, uint32_t v)
{
    b[0] = (unsigned char)(v & 0xFFu);
    b[1] = (unsigned char)((v >> 8) & 0xFFu);
    b[2] = (unsigned char)((v >> 16) & 0xFFu);
    b[3] = (unsigned char)((v >> 24) & 0xFFu);
}
static void put_f32(unsigned char *b, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put_u32(b, u);
}
static void put_i32(unsigned char *b, int32_t v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    put_u32(b, u);
}

/* 1 when a float in memory is the blob's bytes: little-endian binary32. */
static int host_is_blob_order(void)
{
    const float one = 1.0f;
    unsigned char b[4];
    memcpy(b, &one, sizeof b);
    return b[0] == 0x00 && b[1] == 0x00 && b[2] == 0x80 && b[3] == 0x3F;
}

static size_t blob_bytes(int n, int arrays) { return (size_t)HEADER + 4u * (size_t)n * (size_t)arrays + 4u; }

/* ------------------------------------------------------------- writing */

/* Arrays in blob order: z, the depth table θ, p (green when per-colour),
 * then θR, pR, θB, pB. Returns the count (3 or 7), 0 when not storable. */
static int arrays_of(const dhpsf_calib *cal, const float *a[7])
{
    int n;
    if (dhpsf_calib_validate(cal) != DHPSF_OK) return 0;
    n = cal->n;
    a[0] = cal->z_mm;
    a[1] = cal->theta_deg;
    a[2] = cal->p_px;
    if (cal->channels != 3) return 3;
    /* the blob stores green once, as the depth table, so they must agree */
    if (memcmp(cal->theta_deg, cal->theta_ch[1], (size_t)n * sizeof(float)) != 0 ||
        memcmp(cal->p_px, cal->p_ch[1], (size_t)n * sizeof(float)) != 0)
        return -1;
    a[3] = cal->theta_ch[0];
    a[4] = cal->p_ch[0];
    a[5] = cal->theta_ch[2];
    a[6] = cal->p_ch[2];
    return 7;
}

size_t dhpsf_calib_blob_size(const dhpsf_calib *cal)
{
    const float *a[7];
    int k = arrays_of(cal, a);
    return k > 0 ? blob_bytes(cal->n, k) : 0;
}

dhpsf_err dhpsf_calib_blob_write(const dhpsf_calib *cal, void *out, size_t cap, size_t *written)
{
    const float *a[7];
    unsigned char *b = (unsigned char *)out;
    size_t size, off;
    int k, i, j;
    dhpsf_err e;
    if (written) *written = 0;
    if (!out) return DHPSF_ERR_ARG;
    e = dhpsf_calib_validate(cal);
    if (e) return e;
    k = arrays_of(cal, a);
    if (k <= 0) return DHPSF_ERR_ARG;
    size = blob_bytes(cal->n, k);
    if (cap < size) return DHPSF_ERR_SIZE;
    memset(b, 0, HEADER);
    memcpy(b + OFF_MAGIC, magic, 4);
    put_u16(b + OFF_VERSION, DHPSF_CALIB_BLOB_VERSION);
    put_u16(b + OFF_HEADER, HEADER);
    put_u32(b + OFF_TOTAL, (uint32_t)size);
    put_u32(b + OFF_N, (uint32_t)cal->n);
    put_u16(b + OFF_CHANNELS, k == 7 ? 3u : 1u);
    put_u16(b + OFF_FLAGS, 0);
    put_i32(b + OFF_TILE, (int32_t)cal->tile);
    put_i32(b + OFF_Q, (int32_t)cal->q);
    put_f32(b + OFF_SIGMA, cal->sigma_px);
    put_f32(b + OFF_THETA_MIN, cal->theta_min_deg);
    put_f32(b + OFF_THETA_MAX, cal->theta_max_deg);
    put_f32(b + OFF_P_MIN, cal->p_min_px);
    put_f32(b + OFF_P_MAX, cal->p_max_px);
    put_f32(b + OFF_ANN_LO, cal->annulus_lo_px);
    put_f32(b + OFF_ANN_HI, cal->annulus_hi_px);
    put_f32(b + OFF_SMOOTH, cal->smooth_px);
    put_f32(b + OFF_WIENER_SNR, cal->wiener_snr);
    put_f32(b + OFF_CONF_MIN, cal->conf_min);
    put_u32(b + OFF_ARRAYS, (uint32_t)k);
    off = HEADER;
    for (j = 0; j < k; j++)
        for (i = 0; i < cal->n; i++, off += 4) put_f32(b + off, a[j][i]);
    put_u32(b + off, dhpsf_calib_blob_crc32(b, off));
    if (written) *written = size;
    return DHPSF_OK;
}

/* ------------------------------------------------------------- reading */

/* Everything that can be checked on the bytes alone. On success *n and
 * *arrays describe the layout. */
static dhpsf_err check_bytes(const unsigned char *b, size_t len, int *n, int *arrays)
{
    uint32_t total, count, ch, k;
    if (len < 4) return DHPSF_ERR_CAL_TRUNCATED;
    if (memcmp(b + OFF_MAGIC, magic, 4) != 0) return DHPSF_ERR_CAL_VERSION;
    if (len < 8) return DHPSF_ERR_CAL_TRUNCATED;
    if (get_u16(b + OFF_VERSION) != DHPSF_CALIB_BLOB_VERSION || get_u16(b + OFF_HEADER) != HEADER)
        return DHPSF_ERR_CAL_VERSION;
    if (len < 12) return DHPSF_ERR_CAL_TRUNCATED;
    total = get_u32(b + OFF_TOTAL);
    if (total < (uint32_t)blob_bytes(2, 3) || total > (uint32_t)DHPSF_CALIB_BLOB_MAX_BYTES || total % 4u)
        return DHPSF_ERR_CAL_RANGE;
    if (len < total) return DHPSF_ERR_CAL_TRUNCATED;
    /* Sizes are now known to lie inside len: the CRC before any other field
     * is believed. */
    if (dhpsf_calib_blob_crc32(b, total - 4u) != get_u32(b + total - 4u)) return DHPSF_CALIB_BLOB_ERR_CRC;
    if (get_u16(b + OFF_FLAGS) != 0) return DHPSF_ERR_CAL_VERSION;
    count = get_u32(b + OFF_N);
    ch = get_u16(b + OFF_CHANNELS);
    k = get_u32(b + OFF_ARRAYS);
    if (count < 2 || count > DHPSF_CAL_MAX_SAMPLES) return DHPSF_ERR_CAL_RANGE;
    if (!((ch == 1 && k == 3) || (ch == 3 && k == 7))) return DHPSF_ERR_CAL_RANGE;
    if ((size_t)total != blob_bytes((int)count, (int)k)) return DHPSF_ERR_CAL_RANGE;
    *n = (int)count;
    *arrays = (int)k;
    return DHPSF_OK;
}

static void scalars(const unsigned char *b, int n, int arrays, dhpsf_calib *cal)
{
    memset(cal, 0, sizeof *cal);
    cal->n = n;
    cal->channels = arrays == 7 ? 3 : 1;
    cal->tile = (int)get_i32(b + OFF_TILE);
    cal->q = (int)get_i32(b + OFF_Q);
    cal->sigma_px = get_f32(b + OFF_SIGMA);
    cal->theta_min_deg = get_f32(b + OFF_THETA_MIN);
    cal->theta_max_deg = get_f32(b + OFF_THETA_MAX);
    cal->p_min_px = get_f32(b + OFF_P_MIN);
    cal->p_max_px = get_f32(b + OFF_P_MAX);
    cal->annulus_lo_px = get_f32(b + OFF_ANN_LO);
    cal->annulus_hi_px = get_f32(b + OFF_ANN_HI);
    cal->smooth_px = get_f32(b + OFF_SMOOTH);
    cal->wiener_snr = get_f32(b + OFF_WIENER_SNR);
    cal->conf_min = get_f32(b + OFF_CONF_MIN);
}

/* Points cal's arrays at a[0..6] (blob order). */
static void wire(dhpsf_calib *cal, const float *const a[7])
{
    cal->z_mm = a[0];
    cal->theta_deg = a[1];
    cal->p_px = a[2];
    if (cal->channels == 3) {
        cal->theta_ch[0] = a[3];
        cal->p_ch[0] = a[4];
        cal->theta_ch[1] = a[1];
        cal->p_ch[1] = a[2];
        cal->theta_ch[2] = a[5];
        cal->p_ch[2] = a[6];
    }
}

dhpsf_err dhpsf_calib_blob_view(const void *blob, size_t len, dhpsf_calib *cal)
{
    const unsigned char *b = (const unsigned char *)blob;
    const float *a[7];
    int n, k, j;
    dhpsf_err e;
    if (!cal) return DHPSF_ERR_ARG;
    memset(cal, 0, sizeof *cal);
    if (!blob) return DHPSF_ERR_ARG;
    e = check_bytes(b, len, &n, &k);
    if (e) return e;
    if ((uintptr_t)blob % DHPSF_CALIB_BLOB_ALIGN) return DHPSF_ERR_ALIGN;
    if (!host_is_blob_order()) return DHPSF_ERR_FORMAT;
    scalars(b, n, k, cal);
    for (j = 0; j < k; j++) a[j] = (const float *)(const void *)(b + HEADER + 4u * (size_t)n * (size_t)j);
    for (; j < 7; j++) a[j] = NULL;
    wire(cal, a);
    e = dhpsf_calib_validate(cal);
    if (e) memset(cal, 0, sizeof *cal);
    return e;
}

dhpsf_err dhpsf_calib_blob_load(const void *blob, size_t len, dhpsf_calib_buf *buf)
{
    const unsigned char *b = (const unsigned char *)blob;
    float *dst[7];
    const float *a[7];
    int n, k, i, j;
    dhpsf_err e;
    if (!buf) return DHPSF_ERR_ARG;
    memset(&buf->cal, 0, sizeof buf->cal);
    if (!blob) return DHPSF_ERR_ARG;
    e = check_bytes(b, len, &n, &k);
    if (e) return e;
    dst[0] = buf->z_mm;
    if (k == 7) {
        /* green lands in theta_ch[1]/p_ch[1] and is mirrored into the depth
         * arrays, which is where dhpsf_calib_parse keeps both */
        dst[1] = buf->theta_ch[1]; dst[2] = buf->p_ch[1];
        dst[3] = buf->theta_ch[0]; dst[4] = buf->p_ch[0];
        dst[5] = buf->theta_ch[2]; dst[6] = buf->p_ch[2];
    } else {
        dst[1] = buf->theta_deg; dst[2] = buf->p_px;
    }
    for (j = 0; j < k; j++)
        for (i = 0; i < n; i++) dst[j][i] = get_f32(b + HEADER + 4u * ((size_t)n * (size_t)j + (size_t)i));
    if (k == 7) {
        memcpy(buf->theta_deg, buf->theta_ch[1], (size_t)n * sizeof(float));
        memcpy(buf->p_px, buf->p_ch[1], (size_t)n * sizeof(float));
    }
    scalars(b, n, k, &buf->cal);
    for (j = 0; j < 7; j++) a[j] = j < k ? dst[j] : NULL;
    wire(&buf->cal, a);
    /* as parse does: the depth table has arrays of its own */
    buf->cal.theta_deg = buf->theta_deg;
    buf->cal.p_px = buf->p_px;
    e = dhpsf_calib_validate(&buf->cal);
    if (e) memset(&buf->cal, 0, sizeof buf->cal);
    return e;
}

dhpsf_err dhpsf_calib_load(const void *data, size_t len, dhpsf_calib_buf *buf, int *line_out)
{
    if (line_out) *line_out = 0;
    if (data && len >= 4 && memcmp(data, magic, 4) == 0) return dhpsf_calib_blob_load(data, len, buf);
    return dhpsf_calib_parse((const char *)data, len, buf, line_out);
}
