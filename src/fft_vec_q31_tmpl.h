/* Body of the fixed build's vectorised transforms (fft.h), included by a
 * thin per-ISA file (fft_vec_neon_q31.c, fft_vec_sse41_q31.c,
 * fft_vec_avx2_q31.c) that defines V (4 or 8; m and n multiples of V), VEC(name), the vector type vi (V int32 lanes, GCC vector
 * semantics for + - >> and [] ) and four primitives:
 *   vi   q_mulc(vi x, int32_t c)      KissFFT's sround(x·c): (x·c + 2^30) >> 31
 *   void q_cmul(vi ar, vi ai, int32_t wr, int32_t wi, vi *pr, vi *pi)
 *        KissFFT's C_MUL: each part's two 64-bit products summed, then rounded
 *   vi   q_hsum(vi a, vi b)           floor((a + b) / 2) without overflow
 *   vi   q_hdiff(vi a, vi b)          floor((a − b) / 2) without overflow
 * V transforms run side by side, one per lane (the float template's
 * layout: rows V at a time, then V columns of the half spectrum per vector),
 * and each lane does exactly what KissFFT FIXED_POINT=32 does to its
 * transform, in the same order with the same roundings, so the results are
 * KissFFT's bit for bit:
 *  - the complex FFT is decimation in time like kf_work, stage by stage from
 *    the innermost factor out (Stockham, self-sorting): kf_bfly4 / kf_bfly2
 *    with their C_FIXDIV by multiplication with SAMP_MAX/p, and their
 *    twiddles read from KissFFT's own plan (tw[t·k·fstride]);
 *  - a row's real FFT is kiss_fftr's: the complex FFT of n/2 even/odd pairs,
 *    then the split with the super twiddles (and kiss_fftri's merge back);
 *  - the partial cepstrum inverse halves sums and differences in 64 bits as
 *    fft.c's HALF_SUM / HALF_DIFF do.
 * The halving add/sub of NEON is not KissFFT's /2 (it multiplies by
 * 2^31−1 /2), so the stages keep the multiply: bit-exactness with the golden
 * vectors was preferred over one instruction per value. Every buffer is in
 * the plan memory (one plan per worker); nothing allocates. */

#define VALIGN (V * sizeof(int32_t))
#define INLINE static inline __attribute__((always_inline))

static vi loadu(const int32_t *p) { vi v; memcpy(&v, p, sizeof v); return v; }
static void storeu(int32_t *p, vi v) { memcpy(p, &v, sizeof v); }

#define SHUF(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
/* r[i][j] -> r[j][i] */
INLINE void transpose(vi *r)
{
#if V == 4
    const vi t0 = SHUF(r[0], r[1], 0, 4, 1, 5), t1 = SHUF(r[0], r[1], 2, 6, 3, 7);
    const vi t2 = SHUF(r[2], r[3], 0, 4, 1, 5), t3 = SHUF(r[2], r[3], 2, 6, 3, 7);
    r[0] = SHUF(t0, t2, 0, 1, 4, 5);
    r[1] = SHUF(t0, t2, 2, 3, 6, 7);
    r[2] = SHUF(t1, t3, 0, 1, 4, 5);
    r[3] = SHUF(t1, t3, 2, 3, 6, 7);
#else
    vi s[8], u[8];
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

INLINE void store_cpx(int32_t *p, vi re, vi im)
{
#if V == 4
    storeu(p, SHUF(re, im, 0, 4, 1, 5));
    storeu(p + V, SHUF(re, im, 2, 6, 3, 7));
#else
    storeu(p, SHUF(re, im, 0, 8, 1, 9, 2, 10, 3, 11));
    storeu(p + V, SHUF(re, im, 4, 12, 5, 13, 6, 14, 7, 15));
#endif
}

INLINE void load_cpx(const int32_t *p, vi *re, vi *im)
{
    const vi a = loadu(p), b = loadu(p + V);
#if V == 4
    *re = SHUF(a, b, 0, 2, 4, 6);
    *im = SHUF(a, b, 1, 3, 5, 7);
#else
    *re = SHUF(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
    *im = SHUF(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
#endif
}

/* KissFFT's C_FIXDIV(c, 2) and (c, 4): sround(x · (SAMP_MAX / p)) */
#define DIV2(x) q_mulc((x), INT32_MAX / 2)
#define DIV4(x) q_mulc((x), INT32_MAX / 4)

typedef struct {
    vi *xr, *xi, *yr, *yi;      /* ping-pong, max(m, n) vectors each */
    vi *cr, *ci;                /* column blocks: nblk × m vectors */
    int nblk;                   /* ceil(nh / V) */
} vplan;

static size_t up(size_t v) { return (v + VALIGN - 1) & ~(size_t)(VALIGN - 1); }

static size_t vplan_carve(vplan *p, char *base, int m, int n)
{
    const int L = m > n ? m : n, nh = n / 2 + 1, nblk = (nh + V - 1) / V;
    size_t used = 0;
    char *b = base ? (char *)(((uintptr_t)base + VALIGN - 1) & ~(uintptr_t)(VALIGN - 1)) : NULL;
#define TAKE(dst, count) do { if (p) p->dst = (vi *)(void *)(b + used); used = up(used + sizeof(vi) * (size_t)(count)); } while (0)
    TAKE(xr, L); TAKE(xi, L); TAKE(yr, L); TAKE(yi, L);
    TAKE(cr, (size_t)nblk * m); TAKE(ci, (size_t)nblk * m);
#undef TAKE
    if (p) p->nblk = nblk;
    return used + VALIGN;   /* room to align the base */
}

static size_t vec_bytes(int m, int n) { return vplan_carve(NULL, NULL, m, n); }

static void vec_init(dhpsf_fft2 *f, void *mem) { f->vec = mem; }

static void get(const dhpsf_fft2 *f, vplan *p) { vplan_carve(p, (char *)f->vec, f->m, f->n); }

/* One kf_bfly4: inputs at x[a + t·st1] (t = 0..3), outputs at y[o + u·l],
 * twiddles w[0..2]. inv is a constant at every call, so each loop below is
 * branch-free. (The plans' tw[0] is (2^31 − 1, 12), the CORDIC's, not
 * KissFFT's exact (2^31 − 1, 0): its product is not the identity, so no
 * butterfly skips it.) */
INLINE void bf4(const vi *xr, const vi *xi, vi *yr, vi *yi, size_t a, size_t o, size_t st1, size_t l,
                const kiss_fft_cpx *w, int inv)
{
    const vi f0r = DIV4(xr[a]), f0i = DIV4(xi[a]);
    const vi f1r = DIV4(xr[a + st1]), f1i = DIV4(xi[a + st1]);
    const vi f2r = DIV4(xr[a + 2 * st1]), f2i = DIV4(xi[a + 2 * st1]);
    const vi f3r = DIV4(xr[a + 3 * st1]), f3i = DIV4(xi[a + 3 * st1]);
    vi s0r, s0i, s1r, s1i, s2r, s2i, s5r, s5i, ur, ui, s3r, s3i, s4r, s4i;
    q_cmul(f1r, f1i, w[0].r, w[0].i, &s0r, &s0i);
    q_cmul(f2r, f2i, w[1].r, w[1].i, &s1r, &s1i);
    q_cmul(f3r, f3i, w[2].r, w[2].i, &s2r, &s2i);
    s5r = f0r - s1r; s5i = f0i - s1i;
    ur = f0r + s1r; ui = f0i + s1i;
    s3r = s0r + s2r; s3i = s0i + s2i;
    s4r = s0r - s2r; s4i = s0i - s2i;
    yr[o] = ur + s3r; yi[o] = ui + s3i;
    yr[o + 2 * l] = ur - s3r; yi[o + 2 * l] = ui - s3i;
    if (inv) {
        yr[o + l] = s5r - s4i; yi[o + l] = s5i + s4r;
        yr[o + 3 * l] = s5r + s4i; yi[o + 3 * l] = s5i - s4r;
    } else {
        yr[o + l] = s5r + s4i; yi[o + l] = s5i - s4r;
        yr[o + 3 * l] = s5r - s4i; yi[o + 3 * l] = s5i + s4r;
    }
}

/* One radix-4 stage, sub-length l, sp sub-transforms (kf_work's fstride):
 * Y[q·4l + k + u·l] from X[(q + sp·t)·l + k], twiddles tw[t·k·sp]. */
INLINE void stage4(const vi *xr, const vi *xi, vi *yr, vi *yi, const kiss_fft_cpx *tw, size_t l, size_t sp, int inv)
{
    const size_t st1 = sp * l;
    size_t k, q;
    for (k = 0; k < l; k++) {
        const kiss_fft_cpx w[3] = { tw[k * sp], tw[2 * k * sp], tw[3 * k * sp] };
        for (q = 0; q < sp; q++) bf4(xr, xi, yr, yi, q * l + k, q * 4 * l + k, st1, l, w, inv);
    }
}

/* kf_bfly2 likewise (the innermost stage of an odd power of two) */
static void stage2(const vi *xr, const vi *xi, vi *yr, vi *yi, const kiss_fft_cpx *tw, size_t l, size_t sp)
{
    const size_t st1 = sp * l;
    size_t k, q;
    for (k = 0; k < l; k++) {
        const kiss_fft_cpx w = tw[k * sp];
        for (q = 0; q < sp; q++) {
            const size_t a = q * l + k, o = q * 2 * l + k;
            const vi f0r = DIV2(xr[a]), f0i = DIV2(xi[a]);
            const vi f1r = DIV2(xr[a + st1]), f1i = DIV2(xi[a + st1]);
            vi tr, ti;
            q_cmul(f1r, f1i, w.r, w.i, &tr, &ti);
            yr[o + l] = f0r - tr; yi[o + l] = f0i - ti;
            yr[o] = f0r + tr; yi[o] = f0i + ti;
        }
    }
}

/* KissFFT's kiss_fft of plan st on V signals (x: re, im; y: work). Returns 1
 * when the result ended in y, 0 in x. */
static int cfft(const struct kiss_fft_state *st, vi *xr, vi *xi, vi *yr, vi *yi)
{
    const int N = st->nfft, inv = st->inverse;
    const kiss_fft_cpx *tw = st->twiddles;
    int radix[MAXFACTORS], nst = 0, i, l = 1, in_y = 0;
    do radix[nst] = st->factors[2 * nst]; while (st->factors[2 * nst++ + 1] > 1);
    for (i = nst - 1; i >= 0; i--) {
        const int p = radix[i], lp = l * p, sp = N / lp;   /* sp: kf_work's fstride */
        if (p == 4) {
            if (inv) stage4(xr, xi, yr, yi, tw, (size_t)l, (size_t)sp, 1);
            else stage4(xr, xi, yr, yi, tw, (size_t)l, (size_t)sp, 0);
        } else {   /* p == 2 (the plans factor powers of two into 4s and one 2) */
            stage2(xr, xi, yr, yi, tw, (size_t)l, (size_t)sp);
        }
        { vi *t = xr; xr = yr; yr = t; t = xi; xi = yi; yi = t; }
        in_y = !in_y;
        l = lp;
    }
    return in_y;
}

/* kiss_fftr's split of the n/2-point transform z of the even/odd pairs into
 * the half spectrum F[0..n/2] (F separate from z) */
static void split_forward(const struct dhpsf_kfr_state *rs, const vi *zr, const vi *zi, vi *fr, vi *fi)
{
    const int h = rs->substate->nfft;
    const kiss_fft_cpx *sw = rs->super_twiddles;
    const vi zero = { 0 };
    int k;
    {
        const vi tr = DIV2(zr[0]), ti = DIV2(zi[0]);
        fr[0] = tr + ti;
        fr[h] = tr - ti;
        fi[0] = zero;
        fi[h] = zero;
    }
    for (k = 1; k <= h / 2; k++) {
        const vi pkr = DIV2(zr[k]), pki = DIV2(zi[k]);
        const vi nkr = DIV2(zr[h - k]), nki = DIV2(-zi[h - k]);
        const vi f1r = pkr + nkr, f1i = pki + nki, f2r = pkr - nkr, f2i = pki - nki;
        vi tr, ti;
        q_cmul(f2r, f2i, sw[k - 1].r, sw[k - 1].i, &tr, &ti);
        /* HALF_OF of an int32 sum (k = h/2 writes the same bin twice, the
         * second wins, as in kiss_fftr) */
        fr[k] = (f1r + tr) >> 1;
        fi[k] = (f1i + ti) >> 1;
        fr[h - k] = (f1r - tr) >> 1;
        fi[h - k] = (ti - f1i) >> 1;
    }
}

/* kiss_fftri's merge of F[0..n/2] into the n/2-point input t (separate) */
static void merge_inverse(const struct dhpsf_kfr_state *rs, const vi *fr, const vi *fi, vi *tr, vi *ti)
{
    const int h = rs->substate->nfft;
    const kiss_fft_cpx *sw = rs->super_twiddles;
    int k;
    tr[0] = DIV2(fr[0] + fr[h]);
    ti[0] = DIV2(fr[0] - fr[h]);
    for (k = 1; k <= h / 2; k++) {
        const vi kr = DIV2(fr[k]), ki = DIV2(fi[k]);
        const vi cr = DIV2(fr[h - k]), ci = DIV2(-fi[h - k]);
        const vi er = kr + cr, ei = ki + ci, dr = kr - cr, di = ki - ci;
        vi or_, oi;
        q_cmul(dr, di, sw[k - 1].r, sw[k - 1].i, &or_, &oi);
        tr[k] = er + or_;
        ti[k] = ei + oi;
        tr[h - k] = er - or_;
        ti[h - k] = -(ei - oi);
    }
}

/* Rows r0 .. r0+V−1 (lane l: row r0 + l): kiss_fftr of each, the half
 * spectra transposed into the column blocks (lane = column). */
static void rows_forward(const dhpsf_fft2 *f, const vplan *p, const int32_t *tile, int r0)
{
    const int n = f->n, m = f->m, nh = f->nh;
    const struct dhpsf_kfr_state *rs = (const struct dhpsf_kfr_state *)f->row_fwd;
    vi *fr, *fi;
    vi t[2][V];
    int x, l, j, kb;
    for (x = 0; x < n; x += V) {
        for (l = 0; l < V; l++) t[0][l] = loadu(tile + (size_t)(r0 + l) * n + x);
        transpose(t[0]);
        for (j = 0; j < V; j += 2) { p->xr[(x + j) / 2] = t[0][j]; p->xi[(x + j) / 2] = t[0][j + 1]; }
    }
    if (cfft(rs->substate, p->xr, p->xi, p->yr, p->yi)) {
        split_forward(rs, p->yr, p->yi, p->xr, p->xi); fr = p->xr; fi = p->xi;
    } else {
        split_forward(rs, p->xr, p->xi, p->yr, p->yi); fr = p->yr; fi = p->yi;
    }
    for (kb = 0; kb < nh; kb += V) {
        vi *cr = p->cr + (size_t)(kb / V) * m + r0, *ci = p->ci + (size_t)(kb / V) * m + r0;
        const vi zero = { 0 };
        for (j = 0; j < V; j++) {
            t[0][j] = kb + j < nh ? fr[kb + j] : zero;
            t[1][j] = kb + j < nh ? fi[kb + j] : zero;
        }
        transpose(t[0]);
        transpose(t[1]);
        for (l = 0; l < V; l++) { cr[l] = t[0][l]; ci[l] = t[1][l]; }
    }
}

static void vec_forward(const dhpsf_fft2 *f, const int32_t *tile, dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    vplan p;
    int r, b, kb, j, l;
    get(f, &p);
    for (r = 0; r < m; r += V) rows_forward(f, &p, tile, r);
    for (b = 0; b < p.nblk; b++) {
        vi *cr = p.cr + (size_t)b * m, *ci = p.ci + (size_t)b * m;
        const vi *zr, *zi;
        if (cfft((const struct kiss_fft_state *)f->col_fwd, cr, ci, p.yr, p.yi)) { zr = p.yr; zi = p.yi; }
        else { zr = cr; zi = ci; }
        for (kb = 0; kb < m; kb += V) {
            vi tr[V], ti[V];
            for (j = 0; j < V; j++) { tr[j] = zr[kb + j]; ti[j] = zi[kb + j]; }
            transpose(tr);
            transpose(ti);
            for (l = 0; l < V && b * V + l < nh; l++)
                store_cpx(&spec[(size_t)(b * V + l) * m + kb].r, tr[l], ti[l]);
        }
    }
}

/* kiss_fftri of rows ra[0..V−1] (lane l: row ra[l]) of the column blocks
 * (block stride stride_blk); returns the n/2 vectors of even (re) and odd
 * (im) samples. */
static void rows_inverse(const dhpsf_fft2 *f, const vplan *p, int stride_blk, const int *ra,
                         const vi **outr, const vi **outi)
{
    const int nh = f->nh;
    const struct dhpsf_kfr_state *rs = (const struct dhpsf_kfr_state *)f->row_inv;
    int l, kb, j;
    for (kb = 0; kb < nh; kb += V) {
        const vi *br = p->cr + (size_t)(kb / V) * stride_blk, *bi = p->ci + (size_t)(kb / V) * stride_blk;
        vi t[2][V];
        for (l = 0; l < V; l++) { t[0][l] = br[ra[l]]; t[1][l] = bi[ra[l]]; }
        transpose(t[0]);
        transpose(t[1]);
        for (j = 0; j < V && kb + j < nh; j++) { p->yr[kb + j] = t[0][j]; p->yi[kb + j] = t[1][j]; }
    }
    merge_inverse(rs, p->yr, p->yi, p->xr, p->xi);
    if (cfft(rs->substate, p->xr, p->xi, p->yr, p->yi)) { *outr = p->yr; *outi = p->yi; }
    else { *outr = p->xr; *outi = p->xi; }
}

/* Column inverses of spec[nh][m] into the column blocks (lane = column). */
static void cols_inverse(const dhpsf_fft2 *f, vplan *p, const dhpsf_cpx *spec)
{
    const int m = f->m, nh = f->nh;
    int b, kb, l, j;
    for (b = 0; b < p->nblk; b++) {
        vi *cr = p->cr + (size_t)b * m, *ci = p->ci + (size_t)b * m;
        for (kb = 0; kb < m; kb += V) {
            vi tr[V], ti[V];
            for (l = 0; l < V; l++) {
                const vi zero = { 0 };
                if (b * V + l < nh) load_cpx(&spec[(size_t)(b * V + l) * m + kb].r, &tr[l], &ti[l]);
                else { tr[l] = zero; ti[l] = zero; }
            }
            transpose(tr);
            transpose(ti);
            for (j = 0; j < V; j++) { cr[kb + j] = tr[j]; ci[kb + j] = ti[j]; }
        }
        if (cfft((const struct kiss_fft_state *)f->col_inv, cr, ci, p->yr, p->yi)) {
            memcpy(cr, p->yr, sizeof(vi) * (size_t)m);
            memcpy(ci, p->yi, sizeof(vi) * (size_t)m);
        }
    }
}

static void vec_inverse(const dhpsf_fft2 *f, const dhpsf_cpx *spec, int32_t *tile)
{
    const int m = f->m, n = f->n;
    vplan p;
    int r0, l, x, j;
    get(f, &p);
    cols_inverse(f, &p, spec);
    for (r0 = 0; r0 < m; r0 += V) {
        int ra[V];
        const vi *er, *ei;
        for (l = 0; l < V; l++) ra[l] = r0 + l;
        rows_inverse(f, &p, m, ra, &er, &ei);
        for (x = 0; x < n; x += V) {
            vi t[V];
            for (j = 0; j < V; j += 2) { t[j] = er[(x + j) / 2]; t[j + 1] = ei[(x + j) / 2]; }
            transpose(t);
            for (l = 0; l < V; l++) storeu(tile + (size_t)(r0 + l) * n + x, t[l]);
        }
    }
}

static void vec_inverse_sym_partial(const dhpsf_fft2 *f, const int32_t *L, int r, int32_t *out)
{
    const int m = f->m, n = f->n, nh = f->nh, w = 2 * r + 1;
    vplan p;
    int b, k, l, v, u, g;
    get(f, &p);
    /* lane l of block b: columns c = 2(bV + l) (real part) and c + 1
     * (imaginary part, zero past nh), as fft.c pairs them; the w wanted rows
     * of both go to the column blocks (lane = column, block stride w) */
    for (b = 0; 2 * b * V < nh; b++) {
        const vi *zr, *zi;
        const vi zero = { 0 };
        for (k = 0; k < m; k += V) {
            vi ta[V], tb[V];
            for (l = 0; l < V; l++) {
                const int c = 2 * (b * V + l);
                ta[l] = c < nh ? loadu(L + (size_t)c * m + k) : zero;
                tb[l] = c + 1 < nh ? loadu(L + (size_t)(c + 1) * m + k) : zero;
            }
            transpose(ta);
            transpose(tb);
            for (l = 0; l < V; l++) { p.xr[k + l] = ta[l]; p.xi[k + l] = tb[l]; }
        }
        if (cfft((const struct kiss_fft_state *)f->col_inv, p.xr, p.xi, p.yr, p.yi)) { zr = p.yr; zi = p.yi; }
        else { zr = p.xr; zi = p.xi; }
        for (v = -r; v <= r; v++) {
            const int i0 = (v + m) % m, i1 = (m - i0) % m;
            const vi ar = q_hsum(zr[i0], zr[i1]), ai = q_hdiff(zi[i0], zi[i1]);
            const vi br = q_hsum(zi[i0], zi[i1]), bi = q_hdiff(zr[i1], zr[i0]);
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
    for (g = 0; g < w; g += V) {
        int ra[V];
        const vi *er, *ei;
        for (l = 0; l < V; l++) ra[l] = g + l < w ? g + l : w - 1;
        rows_inverse(f, &p, w, ra, &er, &ei);
        for (l = 0; l < V && g + l < w; l++)
            for (u = -r; u <= r; u++) {
                const int t = (u + n) % n;
                out[(size_t)(g + l) * w + (u + r)] = (t & 1) ? ei[t / 2][l] : er[t / 2][l];
            }
    }
}

const dhpsf_fft_vec_ops VEC(dhpsf_fft_vec) = { V, vec_bytes, vec_init, vec_forward, vec_inverse, vec_inverse_sym_partial };
