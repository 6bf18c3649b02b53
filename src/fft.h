/* The library's FFT wrapper over KissFFT: 2-D real transforms of one M×N tile
 * laid out for what the pipeline needs, always out of place, always into
 * memory the workspace owns. */
#ifndef DHPSF_FFT_H
#define DHPSF_FFT_H
#include <stddef.h>

#include <stdint.h>

/* The build's sample: float, or int32 in the fixed build (KissFFT built with
 * FIXED_POINT=32, whose transforms divide by 2 per radix-2 stage, i.e. by
 * the length overall, in both directions). */
#if DHPSF_FIXED
typedef int32_t dhpsf_s;
#else
typedef float dhpsf_s;
#endif
typedef struct { dhpsf_s r, i; } dhpsf_cpx;   /* layout-compatible with kiss_fft_cpx */

/* The float build's own vectorised transforms (fft_vec_f32.c) where the
 * compiler has vector extensions and the target SIMD registers; KissFFT
 * everywhere else, and always in the fixed build. */
#if !DHPSF_FIXED && !defined(DHPSF_NO_VEC) && (defined(__GNUC__) || defined(__clang__)) && \
    (defined(__SSE2__) || defined(__ARM_NEON) || defined(__aarch64__))
#define DHPSF_FFT_VEC 1
#else
#define DHPSF_FFT_VEC 0
#endif
/* The fixed build's vectorised transforms (fft_vec_q31_tmpl.h): the same
 * operations as KissFFT's FIXED_POINT=32 code, lane by lane, so the results
 * are KissFFT's bit for bit. NEON on aarch64 (fft_vec_neon_q31.c); on
 * x86-64 AVX2 (fft_vec_avx2_q31.c, 8 lanes) or SSE4.1 (fft_vec_sse41_q31.c)
 * where the CPU has it. Their lane shuffles need __builtin_shufflevector
 * (Clang, GCC >= 12); DHPSF_NO_VEC keeps KissFFT. */
#if DHPSF_FIXED && !defined(DHPSF_NO_VEC) && (defined(__clang__) || (defined(__GNUC__) && __GNUC__ >= 12)) && \
    (defined(__aarch64__) || defined(__x86_64__))
#define DHPSF_FFT_VEC_Q31 1
#else
#define DHPSF_FFT_VEC_Q31 0
#endif
#define DHPSF_FFT_ANYVEC (DHPSF_FFT_VEC || DHPSF_FFT_VEC_Q31)
/* An 8-lane AVX variant besides, picked at run time (x86-64 only). */
#if DHPSF_FFT_VEC && defined(__x86_64__) && !defined(DHPSF_NO_AVX)
#define DHPSF_FFT_AVX 1
#else
#define DHPSF_FFT_AVX 0
#endif
/* The float build's per-sample loops the compiler vectorises (log power,
 * Wiener gain, tile cut and overlap-add) are built twice there: each body
 * (DHPSF_BODY, always inlined) into an AVX function (8 lanes) and into the
 * baseline (SSE2, 4 lanes), and the exported name calls the AVX one when the
 * CPU has AVX. Elementwise IEEE operations without FMA and sums kept in
 * order, so both give the same bits. (Not target_clones: GCC 12 exports its
 * ifunc whatever the visibility, tests/platform/test_abi.sh.) */
#if (DHPSF_FFT_AVX || (DHPSF_FFT_VEC_Q31 && defined(__x86_64__))) && (defined(__GNUC__) || defined(__clang__))
#define DHPSF_AVX_SPLIT 1
#if DHPSF_FIXED
/* the fixed build's loops need AVX2's integer lanes (VPMULDQ: 32×32→64
 * products, four at once): AVX2, not AVX, in that build */
#define DHPSF_TARGET_AVX __attribute__((target("avx2")))
static inline int dhpsf_cpu_avx(void) { return __builtin_cpu_supports("avx2"); }
#else
#define DHPSF_TARGET_AVX __attribute__((target("avx")))
static inline int dhpsf_cpu_avx(void) { return __builtin_cpu_supports("avx"); }
#endif
#define DHPSF_BODY static inline __attribute__((always_inline))
/* The exported `name` over `body` (a DHPSF_BODY function), params the
 * parenthesised parameter list, args the call's: the AVX build of the body
 * when the CPU has AVX, else the baseline. _VOID for a void body. */
#define DHPSF_AVX_ENTRY(ret, name, body, params, args) \
    DHPSF_TARGET_AVX static ret body##_avx params { return body args; } \
    ret name params { return dhpsf_cpu_avx() ? body##_avx args : body args; }
#define DHPSF_AVX_ENTRY_VOID(name, body, params, args) \
    DHPSF_TARGET_AVX static void body##_avx params { body args; } \
    void name params { if (dhpsf_cpu_avx()) body##_avx args; else body args; }
#else
#define DHPSF_AVX_SPLIT 0
#define DHPSF_BODY static inline
#define DHPSF_AVX_ENTRY(ret, name, body, params, args) ret name params { return body args; }
#define DHPSF_AVX_ENTRY_VOID(name, body, params, args) void name params { body args; }
#endif

struct dhpsf_fft_vec_ops;

typedef struct {
    int m, n, nh;          /* rows, columns, n/2+1 */
    void *row_fwd, *row_inv, *col_fwd, *col_inv;   /* KissFFT plans */
    void *vec;             /* vector plan and work areas; NULL: KissFFT (tests switch) */
    const struct dhpsf_fft_vec_ops *vops;   /* the vector variant in use */
} dhpsf_fft2;

/* Bytes of plan memory for an m×n tile (0 if a size is unsupported). */
size_t dhpsf_fft2_plan_bytes(int m, int n);

/* Builds the plans in mem (dhpsf_fft2_plan_bytes long). 0 ok, -1 bad size. */
int dhpsf_fft2_init(dhpsf_fft2 *f, int m, int n, void *mem, size_t bytes);

/* Forward 2-D FFT of a real m×n tile (row stride n): row real FFTs into
 * rowspec[m][nh], then column FFTs into spec[nh][m] ("transposed half
 * spectrum": spec[c*m + k] is frequency (row k, column c)). Float:
 * unnormalised; fixed: divided by m·n. */
void dhpsf_fft2_forward(const dhpsf_fft2 *f, const dhpsf_s *tile, dhpsf_cpx *rowspec, dhpsf_cpx *spec);

/* Inverse of a Hermitian spectrum given as spec[nh][m] back to a real m×n
 * tile (row stride n); rowspec is scratch. Float: result × m·n; fixed:
 * result / (m·n). */
void dhpsf_fft2_inverse(const dhpsf_fft2 *f, const dhpsf_cpx *spec, dhpsf_cpx *rowspec, dhpsf_s *tile);

/* Inverse of a real, point-symmetric spectrum L[nh][m] (e.g. a log power
 * spectrum), evaluated only at row lags -r..r and column lags -r..r:
 * out[(v+r)*(2r+1) + (u+r)] = C(v, u). Column inverses run two real columns
 * per complex FFT. colbuf: 2*m complex scratch; rows: (2r+1)*nh complex
 * scratch; rowout: n samples scratch. Scaled as dhpsf_fft2_inverse. */
void dhpsf_fft2_inverse_sym_partial(const dhpsf_fft2 *f, const dhpsf_s *L, int r,
                                    dhpsf_cpx *colbuf, dhpsf_cpx *rows, dhpsf_s *rowout, dhpsf_s *out);

#if DHPSF_FFT_ANYVEC
/* fft_vec_tmpl.h (float) and fft_vec_q31_tmpl.h (fixed): the same three
 * transforms, `lanes` at a time. */
typedef struct dhpsf_fft_vec_ops {
    int lanes;
    size_t (*bytes)(int m, int n);
    void (*init)(dhpsf_fft2 *f, void *mem);
    void (*forward)(const dhpsf_fft2 *f, const dhpsf_s *tile, dhpsf_cpx *spec);
    void (*inverse)(const dhpsf_fft2 *f, const dhpsf_cpx *spec, dhpsf_s *tile);
    void (*inverse_sym_partial)(const dhpsf_fft2 *f, const dhpsf_s *L, int r, dhpsf_s *out);
} dhpsf_fft_vec_ops;
#endif
#if DHPSF_FFT_VEC
extern const dhpsf_fft_vec_ops dhpsf_fft_vec_v4;
#if DHPSF_FFT_AVX
extern const dhpsf_fft_vec_ops dhpsf_fft_vec_v8;
#endif
#endif
#if DHPSF_FFT_VEC_Q31
extern const dhpsf_fft_vec_ops dhpsf_fft_vec_q31;
#if defined(__x86_64__)
extern const dhpsf_fft_vec_ops dhpsf_fft_vec_q31_v8;   /* AVX2, 8 lanes */
#endif
#endif
#if DHPSF_FFT_ANYVEC
/* fft_vec_f32.c / the fixed build's file: work-area bytes of the widest
 * variant; picks the variant. */
size_t dhpsf_fft2_vec_bytes(int m, int n);
void dhpsf_fft2_vec_init(dhpsf_fft2 *f, void *mem);
#endif
/* The vector variants this build and CPU can run, i = 0, 1, ...; NULL past
 * the last (at once without vector transforms). For tests. */
const struct dhpsf_fft_vec_ops *dhpsf_fft2_vec_variant(int i);
#endif
