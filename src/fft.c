/* KissFFT glue. Everything KissFFT needs lives in the workspace; we only
 * use the out-of-place, power-of-two paths, which never allocate. */
#include "kiss_config.h"
#include "kiss_fft.h"
#include "kiss_fftr.h"
#include "fft.h"

typedef char dhpsf_cpx_matches_kiss[(sizeof(dhpsf_cpx) == sizeof(kiss_fft_cpx)) ? 1 : -1];

void *dhpsf_kiss_no_malloc(size_t n) { (void)n; return NULL; }
void dhpsf_kiss_no_free(void *p) { (void)p; }

static int pow2_ok(int v) { return v >= 4 && v <= 4096 && (v & (v - 1)) == 0; }

static size_t align16(size_t v) { return (v + 15u) & ~(size_t)15u; }

size_t dhpsf_fft2_plan_bytes(int m, int n)
{
    size_t a = 0, b = 0, c = 0, d = 0;
    if (!pow2_ok(m) || !pow2_ok(n)) return 0;
    kiss_fftr_alloc(n, 0, NULL, &a);
    kiss_fftr_alloc(n, 1, NULL, &b);
    kiss_fft_alloc(m, 0, NULL, &c);
    kiss_fft_alloc(m, 1, NULL, &d);
    return align16(a) + align16(b) + align16(c) + align16(d);
}

int dhpsf_fft2_init(dhpsf_fft2 *f, int m, int n, void *mem, size_t bytes)
{
    char *p = (char *)mem;
    size_t len;
    void **slot[4];
    int k;
    if (dhpsf_fft2_plan_bytes(m, n) == 0 || bytes < dhpsf_fft2_plan_bytes(m, n)) return -1;
    f->m = m; f->n = n; f->nh = n / 2 + 1;
    slot[0] = &f->row_fwd; slot[1] = &f->row_inv; slot[2] = &f->col_fwd; slot[3] = &f->col_inv;
    for (k = 0; k < 4; k++) {
        len = 0;
        if (k < 2) kiss_fftr_alloc(n, k, NULL, &len); else kiss_fft_alloc(m, k - 2, NULL, &len);
        *slot[k] = (k < 2) ? (void *)kiss_fftr_alloc(n, k, p, &len) : (void *)kiss_fft_alloc(m, k - 2, p, &len);
        if (*slot[k] == NULL) return -1;
        p += align16(len);
    }
    return 0;
}

void dhpsf_fft2_forward(const dhpsf_fft2 *f, const dhpsf_s *tile, dhpsf_cpx *rowspec, dhpsf_cpx *spec)
{
    int r, c;
    for (r = 0; r < f->m; r++)
        kiss_fftr((kiss_fftr_cfg)f->row_fwd, tile + (size_t)r * f->n, (kiss_fft_cpx *)(rowspec + (size_t)r * f->nh));
    for (c = 0; c < f->nh; c++)
        kiss_fft_stride((kiss_fft_cfg)f->col_fwd, (const kiss_fft_cpx *)(rowspec + c),
                        (kiss_fft_cpx *)(spec + (size_t)c * f->m), f->nh);
}

void dhpsf_fft2_inverse(const dhpsf_fft2 *f, const dhpsf_cpx *spec, dhpsf_cpx *rowspec, dhpsf_s *tile)
{
    int r, c;
    const int m = f->m, nh = f->nh;
    for (c = 0; c < nh; c++) {
        /* column inverse lands in the last row of rowspec as scratch would
         * alias; use tile memory (m*n floats >= 2*m floats) instead. */
        kiss_fft_cpx *col = (kiss_fft_cpx *)tile;
        kiss_fft((kiss_fft_cfg)f->col_inv, (const kiss_fft_cpx *)(spec + (size_t)c * m), col);
        for (r = 0; r < m; r++) {
            rowspec[(size_t)r * nh + c].r = col[r].r;
            rowspec[(size_t)r * nh + c].i = col[r].i;
        }
    }
    for (r = 0; r < m; r++)
        kiss_fftri((kiss_fftr_cfg)f->row_inv, (const kiss_fft_cpx *)(rowspec + (size_t)r * nh), tile + (size_t)r * f->n);
}

/* Half of a sum and of a difference, without overflow in the fixed build. */
#if DHPSF_FIXED
#define HALF_SUM(a, b) ((dhpsf_s)(((int64_t)(a) + (int64_t)(b)) >> 1))
#define HALF_DIFF(a, b) ((dhpsf_s)(((int64_t)(a) - (int64_t)(b)) >> 1))
#else
#define HALF_SUM(a, b) (0.5f * ((a) + (b)))
#define HALF_DIFF(a, b) (0.5f * ((a) - (b)))
#endif

void dhpsf_fft2_inverse_sym_partial(const dhpsf_fft2 *f, const dhpsf_s *L, int r,
                                    dhpsf_cpx *colbuf, dhpsf_cpx *rows, dhpsf_s *rowout, dhpsf_s *out)
{
    const int m = f->m, n = f->n, nh = f->nh, w = 2 * r + 1;
    kiss_fft_cpx *in = (kiss_fft_cpx *)colbuf, *z = (kiss_fft_cpx *)colbuf + m;
    int c, k, v, u;
    for (c = 0; c < nh; c += 2) {
        const dhpsf_s *a = L + (size_t)c * m;
        const dhpsf_s *b = (c + 1 < nh) ? L + (size_t)(c + 1) * m : NULL;
        for (k = 0; k < m; k++) { in[k].r = a[k]; in[k].i = b ? b[k] : 0; }
        kiss_fft((kiss_fft_cfg)f->col_inv, in, z);
        /* z = A + iB with A, B the (Hermitian) inverses of the two real columns. */
        for (v = -r; v <= r; v++) {
            int i0 = (v + m) % m, i1 = (m - i0) % m;
            dhpsf_cpx *dst = rows + (size_t)(v + r) * nh;
            dst[c].r = HALF_SUM(z[i0].r, z[i1].r);
            dst[c].i = HALF_DIFF(z[i0].i, z[i1].i);
            if (b) {
                dst[c + 1].r = HALF_SUM(z[i0].i, z[i1].i);
                dst[c + 1].i = HALF_DIFF(z[i1].r, z[i0].r);
            }
        }
    }
    for (v = 0; v < w; v++) {
        kiss_fftri((kiss_fftr_cfg)f->row_inv, (const kiss_fft_cpx *)(rows + (size_t)v * nh), rowout);
        for (u = -r; u <= r; u++) out[(size_t)v * w + (u + r)] = rowout[(u + n) % n];
    }
}
