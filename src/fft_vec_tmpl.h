/* Body of the vectorised transforms, included once per vector width by
 * fft_vec_f32.c (V = 4: SSE2, NEON) and fft_vec_avx_f32.c (V = 8, x86-64
 * AVX, chosen at run time): the dav1d _tmpl trick, one source for two
 * instruction sets. The includer defines V and VEC(name), the suffix. See
 * fft_vec_f32.c for the method. */

typedef float vf __attribute__((vector_size(V * sizeof(float))));
#define VALIGN (V * sizeof(float))

/* Lane shuffles: __builtin_shufflevector (Clang, GCC >= 12). Transposing
 * V×V blocks in registers turns row-major tiles and spectra into lanes and
 * back; without it, lane-by-lane copies do the same, slower. */
#if defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12)
#define HAVE_SHUF 1
#define SHUF(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#else
#define HAVE_SHUF 0
#endif

static vf loadu(const float *p) { vf v; memcpy(&v, p, sizeof v); return v; }
static void storeu(float *p, vf v) { memcpy(p, &v, sizeof v); }

/* The shuffles are inlined: called out of line, the V vectors pass through
 * memory at every call (callgrind: 1.2 M instructions per tile in the calls
 * alone with V = 8). */
#define INLINE static inline __attribute__((always_inline))

#if HAVE_SHUF
/* r[i][j] -> r[j][i] */
INLINE void transpose(vf *r)
{
#if V == 4
    const vf t0 = SHUF(r[0], r[1], 0, 4, 1, 5), t1 = SHUF(r[0], r[1], 2, 6, 3, 7);
    const vf t2 = SHUF(r[2], r[3], 0, 4, 1, 5), t3 = SHUF(r[2], r[3], 2, 6, 3, 7);
    r[0] = SHUF(t0, t2, 0, 1, 4, 5);
    r[1] = SHUF(t0, t2, 2, 3, 6, 7);
    r[2] = SHUF(t1, t3, 0, 1, 4, 5);
    r[3] = SHUF(t1, t3, 2, 3, 6, 7);
#else
    vf s[8], u[8];
    int i;
    for (i = 0; i < 8; i += 2) {
        s[i] = SHUF(r[i], r[i + 1], 0, 8, 1, 9, 2, 10, 3, 11);
        s[i + 1] = SHUF(r[i], r[i + 1], 4, 12, 5, 13, 6, 14, 7, 15);
    }
    for (i = 0; i < 8; i += 4) {
        u[i] = SHUF(s[i], s[i + 2], 0, 1, 8, 9, 2, 3, 10, 11);
        u[i + 1] = SHUF(s[i], s[i + 2], 4, 5, 12, 13, 6, 7, 14, 15);
        u[i + 2] = SHUF(s[i + 1], s[i + 3], 0, 1, 8, 9, 2, 3, 10, 11);
        u[i + 3] = SHUF(s[i + 1], s[i + 3], 4, 5, 12, 13, 6, 7, 14, 15);
    }
    for (i = 0; i < 4; i++) {
        r[2 * i] = SHUF(u[i], u[i + 4], 0, 1, 2, 3, 8, 9, 10, 11);
        r[2 * i + 1] = SHUF(u[i], u[i + 4], 4, 5, 6, 7, 12, 13, 14, 15);
    }
#endif
}

/* V complex numbers (re, im lanes) to and from 2V interleaved floats. */
INLINE void store_cpx(float *p, vf re, vf im)
{
#if V == 4
    storeu(p, SHUF(re, im, 0, 4, 1, 5));
    storeu(p + V, SHUF(re, im, 2, 6, 3, 7));
#else
    storeu(p, SHUF(re, im, 0, 8, 1, 9, 2, 10, 3, 11));
    storeu(p + V, SHUF(re, im, 4, 12, 5, 13, 6, 14, 7, 15));
#endif
}

INLINE void load_cpx(const float *p, vf *re, vf *im)
{
    const vf a = loadu(p), b = loadu(p + V);
#if V == 4
    *re = SHUF(a, b, 0, 2, 4, 6);
    *im = SHUF(a, b, 1, 3, 5, 7);
#else
    *re = SHUF(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
    *im = SHUF(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
#endif
}
#else
static void transpose(vf *r)
{
    vf t[V];
    int i, j;
    for (i = 0; i < V; i++)
        for (j = 0; j < V; j++) t[j][i] = r[i][j];
    memcpy(r, t, sizeof t);
}

static void store_cpx(float *p, vf re, vf im)
{
    int l;
    for (l = 0; l < V; l++) { p[2 * l] = re[l]; p[2 * l + 1] = im[l]; }
}

static void load_cpx(const float *p, vf *re, vf *im)
{
    int l;
    for (l = 0; l < V; l++) { (*re)[l] = p[2 * l]; (*im)[l] = p[2 * l + 1]; }
}
#endif

/* The vector work areas of one plan, carved from its memory. */
typedef struct {
    float *tw_m_re, *tw_m_im;   /* 3m/4 twiddles e^(−2πi t/m) */
    float *tw_n_re, *tw_n_im;   /* 3n/4 of length n */
    vf *xr, *xi, *yr, *yi;      /* Stockham ping-pong, max(m, n) vectors each */
    vf *cr, *ci;                /* column blocks: nblk × m vectors */
    int nblk;                   /* ceil(nh / V) */
} vplan;

static size_t up(size_t v) { return (v + VALIGN - 1) & ~(size_t)(VALIGN - 1); }

static size_t vplan_carve(vplan *p, char *base, int m, int n)
{
    const int L = m > n ? m : n, nh = n / 2 + 1, nblk = (nh + V - 1) / V;
    size_t used = 0;
    char *b = base ? (char *)(((uintptr_t)base + VALIGN - 1) & ~(uintptr_t)(VALIGN - 1)) : NULL;
#define TAKE(dst, T, count) do { if (p) p->dst = (T *)(void *)(b + used); used = up(used + sizeof(T) * (size_t)(count)); } while (0)
    TAKE(tw_m_re, float, 3 * m / 4); TAKE(tw_m_im, float, 3 * m / 4);
    TAKE(tw_n_re, float, 3 * n / 4); TAKE(tw_n_im, float, 3 * n / 4);
    TAKE(xr, vf, L); TAKE(xi, vf, L); TAKE(yr, vf, L); TAKE(yi, vf, L);
    TAKE(cr, vf, (size_t)nblk * m); TAKE(ci, vf, (size_t)nblk * m);
#undef TAKE
    if (p) p->nblk = nblk;
    return used + VALIGN;   /* room to align the base */
}

static size_t vec_bytes(int m, int n) { return vplan_carve(NULL, NULL, m, n); }

static void twiddles(float *re, float *im, int len)
{
    int t;
    for (t = 0; t < 3 * len / 4; t++) {
        double a = -6.283185307179586 * (double)t / (double)len;
        re[t] = (float)cos(a);
        im[t] = (float)sin(a);
    }
}

static void vec_init(dhpsf_fft2 *f, void *mem)
{
    vplan p;
    vplan_carve(&p, (char *)mem, f->m, f->n);
    twiddles(p.tw_m_re, p.tw_m_im, f->m);
    twiddles(p.tw_n_re, p.tw_n_im, f->n);
    f->vec = mem;
}

static void get(const dhpsf_fft2 *f, vplan *p) { vplan_carve(p, (char *)f->vec, f->m, f->n); }

/* L-point complex FFT of V independent signals (x: re, im; y: work), sign −1
 * forward, +1 inverse: radix-4 Stockham stages, one radix-2 stage last when
 * log2 L is odd. Returns 1 when the result ended in y, 0 in x. */
static int cfft(const float *twr, const float *twi, int L, int inverse, vf *xr, vf *xi, vf *yr, vf *yi)
{
    int len, s = 1, in_y = 0;
    const float sg = inverse ? -1.0f : 1.0f;   /* conjugate twiddles for the inverse */
    for (len = L; len >= 4; len /= 4, s *= 4) {
        const int q4 = len / 4;
        int p, q;
        for (p = 0; p < q4; p++) {
            const float w1r = twr[p * s], w1i = sg * twi[p * s];
            const float w2r = twr[2 * p * s], w2i = sg * twi[2 * p * s];
            const float w3r = twr[3 * p * s], w3i = sg * twi[3 * p * s];
            const vf *ar = xr + s * p, *ai = xi + s * p;
            const vf *br = ar + s * q4, *bi = ai + s * q4;
            const vf *cr = br + s * q4, *ci = bi + s * q4;
            const vf *dr = cr + s * q4, *di = ci + s * q4;
            vf *o0r = yr + s * 4 * p, *o0i = yi + s * 4 * p;
            vf *o1r = o0r + s, *o1i = o0i + s, *o2r = o1r + s, *o2i = o1i + s, *o3r = o2r + s, *o3i = o2i + s;
            for (q = 0; q < s; q++) {
                const vf apcr = ar[q] + cr[q], apci = ai[q] + ci[q];
                const vf amcr = ar[q] - cr[q], amci = ai[q] - ci[q];
                const vf bpdr = br[q] + dr[q], bpdi = bi[q] + di[q];
                /* j·(b − d), j = −i forward, +i inverse */
                const vf jr = sg * (bi[q] - di[q]), ji = sg * (dr[q] - br[q]);
                const vf t1r = amcr + jr, t1i = amci + ji;
                const vf t2r = apcr - bpdr, t2i = apci - bpdi;
                const vf t3r = amcr - jr, t3i = amci - ji;
                o0r[q] = apcr + bpdr;
                o0i[q] = apci + bpdi;
                o1r[q] = t1r * w1r - t1i * w1i;
                o1i[q] = t1r * w1i + t1i * w1r;
                o2r[q] = t2r * w2r - t2i * w2i;
                o2i[q] = t2r * w2i + t2i * w2r;
                o3r[q] = t3r * w3r - t3i * w3i;
                o3i[q] = t3r * w3i + t3i * w3r;
            }
        }
        { vf *t = xr; xr = yr; yr = t; t = xi; xi = yi; yi = t; }
        in_y = !in_y;
    }
    if (len == 2) {   /* s = L/2: one butterfly per q, twiddle 1 */
        int q;
        for (q = 0; q < s; q++) {
            yr[q] = xr[q] + xr[q + s];
            yi[q] = xi[q] + xi[q + s];
            yr[q + s] = xr[q] - xr[q + s];
            yi[q + s] = xi[q] - xi[q + s];
        }
        in_y = !in_y;
    }
    return in_y;
}

#define CFFT_M(p, inv, xr, xi, yr, yi) cfft((p)->tw_m_re, (p)->tw_m_im, f->m, (inv), (xr), (xi), (yr), (yi))
#define CFFT_N(p, inv, xr, xi, yr, yi) cfft((p)->tw_n_re, (p)->tw_n_im, f->n, (inv), (xr), (xi), (yr), (yi))

/* Row stage of the forward transform: rows r0 + l (real part) and
 * r0 + V + l (imaginary part) of lane l; their half spectra go to the column
 * blocks (lane = column). m is a multiple of 2V (m >= 32, V <= 8). */
static void rows_forward(const dhpsf_fft2 *f, const vplan *p, const float *tile, int r0)
{
    const int n = f->n, m = f->m, nh = f->nh;
    const vf *zr, *zi;
    vf t[4][V];
    int x, l, j, kb;
    for (x = 0; x < n; x += V) {
        for (l = 0; l < V; l++) {
            t[0][l] = loadu(tile + (size_t)(r0 + l) * n + x);
            t[1][l] = loadu(tile + (size_t)(r0 + V + l) * n + x);
        }
        transpose(t[0]);
        transpose(t[1]);
        for (j = 0; j < V; j++) { p->xr[x + j] = t[0][j]; p->xi[x + j] = t[1][j]; }
    }
    if (CFFT_N(p, 0, p->xr, p->xi, p->yr, p->yi)) { zr = p->yr; zi = p->yi; }
    else { zr = p->xr; zi = p->xi; }
    /* blocks of V frequencies k (the last holds only k = n/2, other lanes 0):
     * split the pair's spectra, transpose to lane = k, one store per row */
    for (kb = 0; kb < nh; kb += V) {
        vf *cr = p->cr + (size_t)(kb / V) * m + r0, *ci = p->ci + (size_t)(kb / V) * m + r0;
        for (j = 0; j < V; j++) {
            const int k = kb + j < nh ? kb + j : nh - 1, kc = (n - k) % n;
            const vf zero = { 0.0f };
            const int live = kb + j < nh;
            t[0][j] = live ? 0.5f * (zr[k] + zr[kc]) : zero;
            t[1][j] = live ? 0.5f * (zi[k] - zi[kc]) : zero;
            t[2][j] = live ? 0.5f * (zi[k] + zi[kc]) : zero;
            t[3][j] = live ? 0.5f * (zr[kc] - zr[k]) : zero;
        }
        for (j = 0; j < 4; j++) transpose(t[j]);
        for (l = 0; l < V; l++) {
            cr[l] = t[0][l]; ci[l] = t[1][l];
            cr[V + l] = t[2][l]; ci[V + l] = t[3][l];
        }
    }
}

static void vec_forward(const dhpsf_fft2 *f, const float *tile, dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    vplan p;
    int r, b, kb, j, l;
    get(f, &p);
    for (r = 0; r < m; r += 2 * V) rows_forward(f, &p, tile, r);
    for (b = 0; b < p.nblk; b++) {
        vf *cr = p.cr + (size_t)b * m, *ci = p.ci + (size_t)b * m;
        const vf *zr, *zi;
        if (CFFT_M(&p, 0, cr, ci, p.yr, p.yi)) { zr = p.yr; zi = p.yi; } else { zr = cr; zi = ci; }
        /* V row frequencies at a time, transposed to lane = k, interleaved */
        for (kb = 0; kb < m; kb += V) {
            vf tr[V], ti[V];
            for (j = 0; j < V; j++) { tr[j] = zr[kb + j]; ti[j] = zi[kb + j]; }
            transpose(tr);
            transpose(ti);
            for (l = 0; l < V && b * V + l < nh; l++)
                store_cpx(&spec[(size_t)(b * V + l) * m + kb].r, tr[l], ti[l]);
        }
    }
}

/* Row stage of an inverse: the half spectra of rows a (lane l: row ra[l])
 * and b (rb[l]) are taken from the column blocks, extended by Hermitian
 * symmetry (the imaginary parts at 0 and n/2 ignored, as kiss_fftri does),
 * and inverted together; returns the vectors holding a (real part) and b. */
static void rows_inverse(const dhpsf_fft2 *f, const vplan *p, const vf *cr, const vf *ci, int stride_blk,
                         const int *ra, const int *rb, const vf **outa, const vf **outb)
{
    const int n = f->n, nh = f->nh;
    int k, l, kb;
    for (kb = 0; kb < nh; kb += V) {
        const vf *br = cr + (size_t)(kb / V) * stride_blk, *bi = ci + (size_t)(kb / V) * stride_blk;
        vf t[4][V];
        int j;
        for (l = 0; l < V; l++) {
            t[0][l] = br[ra[l]]; t[1][l] = bi[ra[l]];
            t[2][l] = br[rb[l]]; t[3][l] = bi[rb[l]];
        }
        for (j = 0; j < 4; j++) transpose(t[j]);
        for (j = 0; j < V && kb + j < nh; j++) {
            const vf zero = { 0.0f };
            const vf xar = t[0][j], xbr = t[2][j];
            vf xai = t[1][j], xbi = t[3][j];
            k = kb + j;
            if (k == 0 || k == n / 2) { xai = zero; xbi = zero; }
            /* Z = Xa + i·Xb at k, conj(Xa) + i·conj(Xb) at n − k */
            p->xr[k] = xar - xbi;
            p->xi[k] = xai + xbr;
            if (k > 0 && k < n / 2) {
                p->xr[n - k] = xar + xbi;
                p->xi[n - k] = xbr - xai;
            }
        }
    }
    if (CFFT_N(p, 1, p->xr, p->xi, p->yr, p->yi)) { *outa = p->yr; *outb = p->yi; }
    else { *outa = p->xr; *outb = p->xi; }
}

/* Column inverses of spec[nh][m] into the column blocks (lane = column). */
static void cols_inverse(const dhpsf_fft2 *f, vplan *p, const dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    int b, kb, l, j;
    for (b = 0; b < p->nblk; b++) {
        vf *cr = p->cr + (size_t)b * m, *ci = p->ci + (size_t)b * m;
        for (kb = 0; kb < m; kb += V) {
            vf tr[V], ti[V];
            for (l = 0; l < V; l++) {
                const vf zero = { 0.0f };
                if (b * V + l < nh) load_cpx(&spec[(size_t)(b * V + l) * m + kb].r, &tr[l], &ti[l]);
                else { tr[l] = zero; ti[l] = zero; }
            }
            transpose(tr);
            transpose(ti);
            for (j = 0; j < V; j++) { cr[kb + j] = tr[j]; ci[kb + j] = ti[j]; }
        }
        if (CFFT_M(p, 1, cr, ci, p->yr, p->yi)) {
            memcpy(cr, p->yr, sizeof(vf) * (size_t)m);
            memcpy(ci, p->yi, sizeof(vf) * (size_t)m);
        }
    }
}

static void vec_inverse(const dhpsf_fft2 *f, const dhpsf_cpx *spec, float *tile)
{
    const int m = f->m, n = f->n;
    vplan p;
    int r0, l, x, j;
    get(f, &p);
    cols_inverse(f, &p, spec);
    for (r0 = 0; r0 < m; r0 += 2 * V) {
        int ra[V], rb[V];
        const vf *a, *b;
        for (l = 0; l < V; l++) { ra[l] = r0 + l; rb[l] = r0 + V + l; }
        rows_inverse(f, &p, p.cr, p.ci, m, ra, rb, &a, &b);
        for (x = 0; x < n; x += V) {
            vf ta[V], tb[V];
            for (j = 0; j < V; j++) { ta[j] = a[x + j]; tb[j] = b[x + j]; }
            transpose(ta);
            transpose(tb);
            for (l = 0; l < V; l++) {
                storeu(tile + (size_t)(r0 + l) * n + x, ta[l]);
                storeu(tile + (size_t)(r0 + V + l) * n + x, tb[l]);
            }
        }
    }
}

static void vec_inverse_sym_partial(const dhpsf_fft2 *f, const float *L, int r, float *out)
{
    const int m = f->m, n = f->n, nh = f->nh, w = 2 * r + 1;
    vplan p;
    int b, k, l, v, u, g;
    get(f, &p);
    /* Columns in pairs (c, c+1) per lane, real and imaginary part; block b
     * lane l holds columns 2(bV + l) and 2(bV + l) + 1. The w wanted rows of
     * both go back into the column blocks (lane = column), rows 0..w−1. */
    for (b = 0; 2 * b * V < nh; b++) {
        const vf *zr, *zi;
        const vf zero = { 0.0f };
        /* lane l: columns 2(bV + l) and 2(bV + l) + 1, each contiguous in k:
         * V rows of V samples loaded, transposed to lane = column (columns
         * past nh are zero) */
        for (k = 0; k < m; k += V) {
            vf ta[V], tb[V];
            for (l = 0; l < V; l++) {
                const int c = 2 * (b * V + l);
                ta[l] = c < nh ? loadu(L + (size_t)c * m + k) : zero;
                tb[l] = c + 1 < nh ? loadu(L + (size_t)(c + 1) * m + k) : zero;
            }
            transpose(ta);
            transpose(tb);
            for (l = 0; l < V; l++) { p.xr[k + l] = ta[l]; p.xi[k + l] = tb[l]; }
        }
        if (CFFT_M(&p, 1, p.xr, p.xi, p.yr, p.yi)) { zr = p.yr; zi = p.yi; } else { zr = p.xr; zi = p.xi; }
        for (v = -r; v <= r; v++) {
            const int i0 = (v + m) % m, i1 = (m - i0) % m;
            const vf ar = 0.5f * (zr[i0] + zr[i1]), ai = 0.5f * (zi[i0] - zi[i1]);
            const vf br = 0.5f * (zi[i0] + zi[i1]), bi = 0.5f * (zr[i1] - zr[i0]);
            for (l = 0; l < V; l++) {
                const int c = 2 * (b * V + l);
                if (c < nh) { p.cr[(size_t)(c / V) * w + v + r][c % V] = ar[l]; p.ci[(size_t)(c / V) * w + v + r][c % V] = ai[l]; }
                if (c + 1 < nh) {
                    p.cr[(size_t)((c + 1) / V) * w + v + r][(c + 1) % V] = br[l];
                    p.ci[(size_t)((c + 1) / V) * w + v + r][(c + 1) % V] = bi[l];
                }
            }
        }
    }
    /* w rows, 2V per inverse */
    for (g = 0; g < w; g += 2 * V) {
        int ra[V], rb[V];
        const vf *a, *bv;
        for (l = 0; l < V; l++) {
            ra[l] = g + l < w ? g + l : w - 1;
            rb[l] = g + V + l < w ? g + V + l : w - 1;
        }
        rows_inverse(f, &p, p.cr, p.ci, w, ra, rb, &a, &bv);
        for (l = 0; l < V; l++) {
            if (g + l < w)
                for (u = -r; u <= r; u++) out[(size_t)(g + l) * w + (u + r)] = a[(u + n) % n][l];
            if (g + V + l < w)
                for (u = -r; u <= r; u++) out[(size_t)(g + V + l) * w + (u + r)] = bv[(u + n) % n][l];
        }
    }
}


const dhpsf_fft_vec_ops VEC(dhpsf_fft_vec) = { V, vec_bytes, vec_init, vec_forward, vec_inverse, vec_inverse_sym_partial };
