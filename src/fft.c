/* KissFFT glue. Everything KissFFT needs lives in the workspace; we only
 * use the out-of-place, power-of-two paths, which never allocate. */
#include "kiss_config.h"
#include "kiss_fft.h"
#include "kiss_fftr.h"
#include "_kiss_fft_guts.h"
#include "fft.h"
#include "fixmath.h"
#include "kiss_plan.h"

typedef char dhpsf_cpx_matches_kiss[(sizeof(dhpsf_cpx) == sizeof(kiss_fft_cpx)) ? 1 : -1];

void *dhpsf_kiss_no_malloc(size_t n) { (void)n; return NULL; }
void dhpsf_kiss_no_free(void *p) { (void)p; }

static int pow2_ok(int v) { return v >= 4 && v <= 4096 && (v & (v - 1)) == 0; }

static size_t align16(size_t v) { return (v + 15u) & ~(size_t)15u; }

#if DHPSF_FIXED
/* The fixed build fills KissFFT's plans itself: kiss_fft_alloc computes its
 * twiddles with double-precision cos/sin, which a core without floating
 * point must not link. Same layout, same factorisation (radix 4, then 2),
 * twiddles by a Q30 CORDIC (within 32 Q31 steps of KissFFT's own; 22 measured).
 * The real-FFT state mirrors struct kiss_fftr_state of KissFFT 131
 * (kiss_fftr.c, pinned by scripts/kissfft.pin); tests/platform/kissplan.c compares
 * these plans with KissFFT's. */

static kiss_fft_cpx q31_of_angle(uint32_t bam)
{
    int32_t c, s;
    kiss_fft_cpx z;
    dhpsf_sincos_q30(bam, &c, &s);
    z.r = dhpsf_sat32((int64_t)c * 2);
    z.i = dhpsf_sat32((int64_t)s * 2);
    return z;
}

static void *plan_c(int nfft, int inverse, void *mem, size_t *len)
{
    size_t need = sizeof(struct kiss_fft_state) + sizeof(kiss_fft_cpx) * (size_t)(nfft - 1);
    struct kiss_fft_state *st = (struct kiss_fft_state *)mem;
    int i, k = 0, v = nfft, p = 4;
    if (!mem || *len < need) { *len = need; return NULL; }
    *len = need;
    st->nfft = nfft;
    st->inverse = inverse;
    for (i = 0; i < nfft; i++) {
        uint32_t a = (uint32_t)((((uint64_t)i) << 32) / (uint64_t)nfft);
        st->twiddles[i] = q31_of_angle(inverse ? a : 0u - a);
    }
    do {
        while (v % p) p = 2;
        v /= p;
        st->factors[k++] = p;
        st->factors[k++] = v;
    } while (v > 1);
    return st;
}

static void *plan_r(int nfft, int inverse, void *mem, size_t *len)
{
    const int h = nfft / 2;
    size_t sub = 0, need;
    struct dhpsf_kfr_state *st = (struct dhpsf_kfr_state *)mem;
    int i;
    plan_c(h, inverse, NULL, &sub);
    need = sizeof(struct dhpsf_kfr_state) + sub + sizeof(kiss_fft_cpx) * (size_t)(h * 3 / 2);
    if (!mem || *len < need) { *len = need; return NULL; }
    *len = need;
    st->substate = (kiss_fft_cfg)(void *)(st + 1);
    st->tmpbuf = (kiss_fft_cpx *)(void *)((char *)st->substate + sub);
    st->super_twiddles = st->tmpbuf + h;
    plan_c(h, inverse, st->substate, &sub);
    for (i = 0; i < h / 2; i++) {
        /* phase −π((i+1)/h + ½), as a binary angle */
        uint32_t a = (uint32_t)((((uint64_t)(i + 1)) << 31) / (uint64_t)h) + 0x40000000u;
        st->super_twiddles[i] = q31_of_angle(inverse ? a : 0u - a);
    }
    return st;
}
#define PLAN_R(n, inv, mem, len) plan_r((n), (inv), (mem), (len))
#define PLAN_C(n, inv, mem, len) plan_c((n), (inv), (mem), (len))
#else
#define PLAN_R(n, inv, mem, len) ((void *)kiss_fftr_alloc((n), (inv), (mem), (len)))
#define PLAN_C(n, inv, mem, len) ((void *)kiss_fft_alloc((n), (inv), (mem), (len)))
#endif

#if DHPSF_FFT_VEC_Q31
/* The fixed build's vector variants this CPU runs: NEON on aarch64; on
 * x86-64 SSE4.1 (4 lanes) and AVX2 (8), where the CPU has them (none:
 * KissFFT). */
const struct dhpsf_fft_vec_ops *dhpsf_fft2_vec_variant(int i)
{
#if defined(__x86_64__)
    const dhpsf_fft_vec_ops *v[2];
    int n = 0;
    __builtin_cpu_init();
    if (__builtin_cpu_supports("sse4.1")) v[n++] = &dhpsf_fft_vec_q31;
    if (__builtin_cpu_supports("avx2")) v[n++] = &dhpsf_fft_vec_q31_v8;
    return i >= 0 && i < n ? v[i] : NULL;
#else
    return i == 0 ? &dhpsf_fft_vec_q31 : NULL;
#endif
}

size_t dhpsf_fft2_vec_bytes(int m, int n)
{
    size_t a = dhpsf_fft_vec_q31.bytes(m, n);
#if defined(__x86_64__)
    if (dhpsf_fft_vec_q31_v8.bytes(m, n) > a) a = dhpsf_fft_vec_q31_v8.bytes(m, n);
#endif
    return a;
}

/* the widest variant whose lanes divide the tile */
void dhpsf_fft2_vec_init(dhpsf_fft2 *f, void *mem)
{
    const dhpsf_fft_vec_ops *o;
    int i;
    f->vops = NULL;
    for (i = 0; (o = dhpsf_fft2_vec_variant(i)) != NULL; i++)
        if (f->m % o->lanes == 0 && f->n % o->lanes == 0 && (!f->vops || o->lanes > f->vops->lanes)) f->vops = o;
    if (f->vops) f->vops->init(f, mem);
}
#endif

#if !DHPSF_FFT_ANYVEC
const struct dhpsf_fft_vec_ops *dhpsf_fft2_vec_variant(int i)
{
    (void)i;
    return NULL;
}
#endif

size_t dhpsf_fft2_plan_bytes(int m, int n)
{
    size_t a = 0, b = 0, c = 0, d = 0;
    if (!pow2_ok(m) || !pow2_ok(n)) return 0;
    PLAN_R(n, 0, NULL, &a);
    PLAN_R(n, 1, NULL, &b);
    PLAN_C(m, 0, NULL, &c);
    PLAN_C(m, 1, NULL, &d);
#if DHPSF_FFT_ANYVEC
    return align16(a) + align16(b) + align16(c) + align16(d) + align16(dhpsf_fft2_vec_bytes(m, n));
#else
    return align16(a) + align16(b) + align16(c) + align16(d);
#endif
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
        if (k < 2) PLAN_R(n, k, NULL, &len); else PLAN_C(m, k - 2, NULL, &len);
        *slot[k] = (k < 2) ? PLAN_R(n, k, p, &len) : PLAN_C(m, k - 2, p, &len);
        if (*slot[k] == NULL) return -1;
        p += align16(len);
    }
    f->vec = NULL;
    f->vops = NULL;
#if DHPSF_FFT_ANYVEC
    dhpsf_fft2_vec_init(f, p);
#endif
    return 0;
}

void dhpsf_fft2_forward(const dhpsf_fft2 *f, const dhpsf_s *tile, dhpsf_cpx *rowspec, dhpsf_cpx *spec)
{
    int r, c;
#if DHPSF_FFT_ANYVEC
    if (f->vec) { f->vops->forward(f, tile, spec); return; }
#endif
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
#if DHPSF_FFT_ANYVEC
    if (f->vec) { f->vops->inverse(f, spec, tile); return; }
#endif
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
#if DHPSF_FFT_ANYVEC
    if (f->vec) { f->vops->inverse_sym_partial(f, L, r, out); return; }
#endif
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
