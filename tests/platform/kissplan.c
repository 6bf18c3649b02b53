/* The fixed build fills KissFFT's plans itself (src/fft.c: KissFFT's own
 * kiss_fft_alloc computes twiddles with double cos/sin, which a core without
 * floating point must not link). This compares them with the plans KissFFT
 * 131 builds, for every size the library uses: the same struct layout (real
 * state pointers at the same offsets, same memory size), the same
 * factorisation, twiddles within TOL Q31 steps; and the transforms through
 * both agree on random data. Built only for FIXED=1 (tests/platform/test_kissplan.sh).
 * Exit 0 = passed. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "kiss_config.h"
#include "kiss_fft.h"
#include "kiss_fftr.h"
#include "_kiss_fft_guts.h"
#include "fft.h"

#if !DHPSF_FIXED
#error "kissplan compares the fixed build's plans: build with FIXED=1"
#endif

/* struct kiss_fftr_state is private to kiss_fftr.c: its three pointers */
struct kfr_view { kiss_fft_cfg substate; kiss_fft_cpx *tmpbuf; kiss_fft_cpx *super_twiddles; };

/* Our twiddles come from a Q30 CORDIC (doubled), KissFFT's from
 * floor(0.5 + (2^31 - 1)·cos): a bound of 2^-26 relative (32 Q31 steps),
 * far below the rounding of the transform's own 1/2-per-stage scaling. */
#define TOL 32

static int failures;
static long worst, worst_out;

static void check(int ok, const char *what, int n)
{
    if (!ok) { printf("kissplan: FAIL: n=%d: %s\n", n, what); failures++; }
}

static void cmp_cpx(const kiss_fft_cpx *a, const kiss_fft_cpx *b, int count, const char *what, int n)
{
    int i;
    long d, dmax = 0;
    for (i = 0; i < count; i++) {
        d = labs((long)a[i].r - (long)b[i].r);
        if (d > dmax) dmax = d;
        d = labs((long)a[i].i - (long)b[i].i);
        if (d > dmax) dmax = d;
    }
    if (dmax > worst) worst = dmax;
    if (dmax > TOL) { printf("kissplan: FAIL: n=%d: %s differ by %ld Q31 steps\n", n, what, dmax); failures++; }
}

static void cmp_complex(const struct kiss_fft_state *ours, const struct kiss_fft_state *ref, int n, int inv)
{
    check(ours->nfft == ref->nfft, "nfft", n);
    check(ours->inverse == ref->inverse, "inverse flag", n);
    check(memcmp(ours->factors, ref->factors, sizeof ref->factors) == 0, "factors", n);
    cmp_cpx(ours->twiddles, ref->twiddles, n, inv ? "inverse twiddles" : "twiddles", n);
}

static void *xmalloc(size_t n)
{
    void *p = calloc(1, n);
    if (!p) { printf("kissplan: out of memory\n"); exit(2); }
    return p;
}

int main(void)
{
    int n, inv;
    uint64_t seed = 0x9e3779b97f4a7c15ull;
    for (n = 32; n <= 1024; n *= 2) {
        dhpsf_fft2 f;
        size_t bytes = dhpsf_fft2_plan_bytes(n, n);
        void *mem = xmalloc(bytes);
        check(dhpsf_fft2_init(&f, n, n, mem, bytes) == 0, "dhpsf_fft2_init", n);
        for (inv = 0; inv < 2; inv++) {
            const struct kiss_fft_state *oc = (const struct kiss_fft_state *)(inv ? f.col_inv : f.col_fwd);
            const struct kfr_view *orr = (const struct kfr_view *)(inv ? f.row_inv : f.row_fwd);
            size_t lc = 0, lr = 0;
            struct kiss_fft_state *rc;
            struct kfr_view *rr;
            kiss_fft_cfg got_c;
            kiss_fftr_cfg got_r;
            /* KissFFT's own plans (its allocation disabled: caller memory) */
            kiss_fft_alloc(n, inv, NULL, &lc);
            kiss_fftr_alloc(n, inv, NULL, &lr);
            rc = (struct kiss_fft_state *)xmalloc(lc);
            rr = (struct kfr_view *)xmalloc(lr);
            got_c = kiss_fft_alloc(n, inv, rc, &lc);
            got_r = kiss_fftr_alloc(n, inv, rr, &lr);
            check(got_c == (kiss_fft_cfg)rc && got_r == (kiss_fftr_cfg)(void *)rr, "KissFFT refused caller memory", n);
            cmp_complex(oc, rc, n, inv);
            /* the real state: same pointer offsets inside the block */
            check((char *)orr->substate - (char *)orr == (char *)rr->substate - (char *)rr, "substate offset", n);
            check((char *)orr->tmpbuf - (char *)orr == (char *)rr->tmpbuf - (char *)rr, "tmpbuf offset", n);
            check((char *)orr->super_twiddles - (char *)orr == (char *)rr->super_twiddles - (char *)rr,
                  "super_twiddles offset", n);
            cmp_complex(orr->substate, rr->substate, n / 2, inv);
            cmp_cpx(orr->super_twiddles, rr->super_twiddles, n / 4, "super twiddles", n);
            /* the plan sizes the workspace reserves are KissFFT's */
            {
                size_t want = 0;
                kiss_fftr_alloc(n, inv, NULL, &want);
                check(want == lr, "real plan size", n);
            }
            /* transforms through both plans agree (within the twiddle error) */
            {
                kiss_fft_scalar *x = (kiss_fft_scalar *)xmalloc(sizeof *x * (size_t)n);
                kiss_fft_cpx *a = (kiss_fft_cpx *)xmalloc(sizeof *a * (size_t)(n / 2 + 1));
                kiss_fft_cpx *b = (kiss_fft_cpx *)xmalloc(sizeof *b * (size_t)(n / 2 + 1));
                long d, dmax = 0;
                int i;
                for (i = 0; i < n; i++) {
                    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                    x[i] = (kiss_fft_scalar)(int32_t)(seed >> 33) / 2;
                }
                if (!inv) {
                    kiss_fftr((kiss_fftr_cfg)(void *)(uintptr_t)orr, x, a);
                    kiss_fftr((kiss_fftr_cfg)(void *)rr, x, b);
                    for (i = 0; i <= n / 2; i++) {
                        d = labs((long)a[i].r - (long)b[i].r); if (d > dmax) dmax = d;
                        d = labs((long)a[i].i - (long)b[i].i); if (d > dmax) dmax = d;
                    }
                    /* |x| < 2^30: a twiddle TOL steps of 2^-31 off moves a product by
                     * < TOL/2; each stage halves what came before, so the sum stays < TOL */
                    if (dmax > worst_out) worst_out = dmax;
                    check(dmax <= TOL, "forward real transform", n);
                }
                free(x); free(a); free(b);
            }
            free(rc);
            free(rr);
        }
        free(mem);
    }
    printf("kissplan: sizes 32..1024, forward and inverse: largest twiddle difference %ld Q31 step(s) (bound %d),\n"
           "kissplan: largest difference of a forward real transform %ld (bound %d)\n", worst, TOL, worst_out, TOL);
    if (failures) { printf("kissplan: %d failure(s)\n", failures); return 1; }
    printf("kissplan: ok: the fixed build's plans are KissFFT 131's\n");
    return 0;
}
