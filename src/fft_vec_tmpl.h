/* Body of the vectorised transforms, included once per vector width by
 * fft_vec_f32.c (V = 4: SSE2, NEON) and fft_vec_avx_f32.c (V = 8, x86-64
 * AVX, chosen at run time): the dav1d _tmpl trick, one source for two
 * instruction sets. The includer defines V and VEC(name), the suffix. See
 * fft_vec_f32.c for the method. */

typedef float vf __attribute__((vector_size(V * sizeof(float))));
#define VALIGN (V * sizeof(float))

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
 * blocks (lane = column). nrows < 2V rows at the end are zero-padded. */
static void rows_forward(const dhpsf_fft2 *f, const vplan *p, const float *tile, int r0, int nrows)
{
    const int n = f->n, m = f->m, nh = f->nh;
    const vf *zr, *zi;
    int x, l, k;
    for (x = 0; x < n; x++) {
        vf a, b;
        for (l = 0; l < V; l++) {
            a[l] = l < nrows ? tile[(size_t)(r0 + l) * n + x] : 0.0f;
            b[l] = V + l < nrows ? tile[(size_t)(r0 + V + l) * n + x] : 0.0f;
        }
        p->xr[x] = a;
        p->xi[x] = b;
    }
    if (CFFT_N(p, 0, p->xr, p->xi, p->yr, p->yi)) { zr = p->yr; zi = p->yi; }
    else { zr = p->xr; zi = p->xi; }
    for (k = 0; k < nh; k++) {
        const int kc = (n - k) % n, blk = k / V, lane = k % V;
        const vf ar = 0.5f * (zr[k] + zr[kc]), ai = 0.5f * (zi[k] - zi[kc]);
        const vf br = 0.5f * (zi[k] + zi[kc]), bi = 0.5f * (zr[kc] - zr[k]);
        vf *cr = p->cr + (size_t)blk * m, *ci = p->ci + (size_t)blk * m;
        for (l = 0; l < V && l < nrows; l++) { cr[r0 + l][lane] = ar[l]; ci[r0 + l][lane] = ai[l]; }
        for (l = 0; l < V && V + l < nrows; l++) { cr[r0 + V + l][lane] = br[l]; ci[r0 + V + l][lane] = bi[l]; }
    }
}

static void vec_forward(const dhpsf_fft2 *f, const float *tile, dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    vplan p;
    int r, b, k, l;
    get(f, &p);
    for (r = 0; r < m; r += 2 * V) rows_forward(f, &p, tile, r, m - r < 2 * V ? m - r : 2 * V);
    for (b = 0; b < p.nblk; b++) {
        vf *cr = p.cr + (size_t)b * m, *ci = p.ci + (size_t)b * m;
        const vf *zr, *zi;
        if (CFFT_M(&p, 0, cr, ci, p.yr, p.yi)) { zr = p.yr; zi = p.yi; } else { zr = cr; zi = ci; }
        for (l = 0; l < V && b * V + l < nh; l++) {
            dhpsf_cpx *o = spec + (size_t)(b * V + l) * m;
            for (k = 0; k < m; k++) { o[k].r = zr[k][l]; o[k].i = zi[k][l]; }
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
    int k, l;
    for (k = 0; k < nh; k++) {
        const int blk = k / V, lane = k % V;
        const vf *br = cr + (size_t)blk * stride_blk, *bi = ci + (size_t)blk * stride_blk;
        vf xar, xai, xbr, xbi;
        for (l = 0; l < V; l++) {
            xar[l] = br[ra[l]][lane]; xai[l] = bi[ra[l]][lane];
            xbr[l] = br[rb[l]][lane]; xbi[l] = bi[rb[l]][lane];
        }
        if (k == 0 || k == n / 2) { const vf zero = { 0.0f }; xai = zero; xbi = zero; }
        /* Z = Xa + i·Xb at k, conj(Xa) + i·conj(Xb) at n − k */
        p->xr[k] = xar - xbi;
        p->xi[k] = xai + xbr;
        if (k > 0 && k < n / 2) {
            p->xr[n - k] = xar + xbi;
            p->xi[n - k] = xbr - xai;
        }
    }
    if (CFFT_N(p, 1, p->xr, p->xi, p->yr, p->yi)) { *outa = p->yr; *outb = p->yi; }
    else { *outa = p->xr; *outb = p->xi; }
}

/* Column inverses of spec[nh][m] into the column blocks (lane = column). */
static void cols_inverse(const dhpsf_fft2 *f, vplan *p, const dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    int b, k, l;
    for (b = 0; b < p->nblk; b++) {
        vf *cr = p->cr + (size_t)b * m, *ci = p->ci + (size_t)b * m;
        for (k = 0; k < m; k++) {
            vf zr, zi;
            for (l = 0; l < V; l++) {
                const int c = b * V + l;
                zr[l] = c < nh ? spec[(size_t)c * m + k].r : 0.0f;
                zi[l] = c < nh ? spec[(size_t)c * m + k].i : 0.0f;
            }
            cr[k] = zr;
            ci[k] = zi;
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
    int r0, l, x;
    get(f, &p);
    cols_inverse(f, &p, spec);
    for (r0 = 0; r0 < m; r0 += 2 * V) {
        int ra[V], rb[V], na = 0, nb = 0;
        const vf *a, *b;
        for (l = 0; l < V; l++) {
            ra[l] = r0 + l < m ? r0 + l : m - 1;
            rb[l] = r0 + V + l < m ? r0 + V + l : m - 1;
            if (r0 + l < m) na = l + 1;
            if (r0 + V + l < m) nb = l + 1;
        }
        rows_inverse(f, &p, p.cr, p.ci, m, ra, rb, &a, &b);
        for (l = 0; l < na; l++) {
            float *o = tile + (size_t)(r0 + l) * n;
            for (x = 0; x < n; x++) o[x] = a[x][l];
        }
        for (l = 0; l < nb; l++) {
            float *o = tile + (size_t)(r0 + V + l) * n;
            for (x = 0; x < n; x++) o[x] = b[x][l];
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
        for (k = 0; k < m; k++) {
            vf a, bb;
            for (l = 0; l < V; l++) {
                const int c = 2 * (b * V + l);
                a[l] = c < nh ? L[(size_t)c * m + k] : 0.0f;
                bb[l] = c + 1 < nh ? L[(size_t)(c + 1) * m + k] : 0.0f;
            }
            p.xr[k] = a;
            p.xi[k] = bb;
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
