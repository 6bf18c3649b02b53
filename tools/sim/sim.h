/* What the simulator's files share (tools/sim/; docs/simulator.md). */
#ifndef DHPSF_SIM_SIM_H
#define DHPSF_SIM_SIM_H
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>

#include "cfft.h"
#include "imgio.h"
#include "optics.h"
#include "outfile.h"
#include "preview.h"
#include "toolutil.h"

#define PROG "dhpsf-sim"
#define PI 3.14159265358979323846

#define die(...) tool_die(PROG, __VA_ARGS__)
#define xmalloc(n) tool_xmalloc(PROG, (n))
#define xcalloc(n, size) tool_xcalloc(PROG, (n), (size))

/* splitmix64 as a stream (rng.c) */
typedef struct {
    uint64_t s;
    int have_gauss;
    double gauss;
} rng_t;

typedef enum {
    PSF_OPTICS = 0,  /* Fourier optics of the designed CGH (optics.c), the default */
    PSF_TWO_LOBE = 1 /* two isotropic Gaussian lobes at ±p(cos θ, sin θ): quick tests */
} psf_kind;

/* The PSF model (psf.c): everything else only sees rendered kernels. */
typedef struct {
    psf_kind kind;
    /* two-lobe model */
    double za, zb;   /* mm: θ is linear through (za, tha) and (zb, thb) */
    double tha, thb; /* degrees */
    double zref;     /* mm */
    double p0;       /* px: p at zref */
    double dpdz;     /* px/mm */
    double sigma;    /* px: lobe sd */
    /* Fourier optics */
    const char *kind_name;
    const char *cgh_path; /* a designed element (dhpsf-sim design), or NULL: design now */
    optics_params op;     /* the camera; from the element's file when cgh_path is given */
    double lambda_nm;     /* wavelength rendered now; 0 = the design wavelength */
    cgh_t cgh;
    int have_cgh;
    pupil_t pupil, clear; /* for pupil_lambda */
    double pupil_lambda;
    double *buf; /* nfft² */
} psf_model;

/* A subcommand's options (options.c). */
typedef enum { OPT_STR, OPT_INT, OPT_I32, OPT_DBL, OPT_WXH, OPT_FLAG } opt_type;

typedef struct {
    const char *name; /* without the leading "--" */
    opt_type type;
    void *ptr; /* const char **, long *, double *, long[2] */
    double lo, hi;
    int set;
} opt_def;

#define MAX_OPTS 96

typedef struct {
    opt_def d[MAX_OPTS];
    int n;
    const char *cmd;
} opt_table;


/* options.c */
extern const char *const channel_names[3];

/* rng.c */
uint64_t mix64(uint64_t z);
void rng_seed(rng_t *r, uint64_t seed, uint64_t stream);
double rng_uniform(rng_t *r);
double rng_gauss(rng_t *r);
double rng_poisson(rng_t *r, double mean);

/* simio.c */
void mkdir_p(const char *path);
void join(char *out, size_t cap, const char *dir, const char *name);
/* a file written whole or not at all (outfile.h); the program ends on an error */
FILE *xfopen(const char *path);
void xfclose(FILE *f, const char *path);
void progress(const char *what, long done, long total);
int mirror(int i, int n);
void write_pnm(const char *path, float *const *planes, int nch, int w, int h, int maxval);
void write_pgm(const char *path, const float *dn, int w, int h, int maxval);
void read_pnm(const char *path, img_t *img);
void read_pfm1(const char *path, float **data, int *w, int *h);
#define ends_with tool_ends_with

/* psf.c */
void psf_model_default(psf_model *m);
void design_progress(long done, long total);
void psf_prepare(psf_model *m, double lambda_nm);
void psf_release(psf_model *m);
void psf_geometry(psf_model *m, double z, double *theta, double *p);
int psf_support(psf_model *m, double zlo, double zhi);
void psf_render(psf_model *m, double z, double cx, double cy, float *out, int w, int h);
void psf_render_focus(psf_model *m, double cx, double cy, float *out, int w, int h);
void psf_describe(FILE *f, psf_model *m);

/* options.c */
void opt_add(opt_table *t, const char *name, opt_type type, void *ptr, double lo, double hi);
int opt_was_set(const opt_table *t, const char *name);
int opt_parse(opt_table *t, int argc, char **argv, int first, const char **pos, int maxpos);
void opt_add_psf(opt_table *t, psf_model *m);
void psf_check(const opt_table *t, psf_model *m);
void parse_wavelengths(const char *s, double out[3]);
int channel_index(const char *s);

/* stack.c */
int cmd_stack(int argc, char **argv);

/* texture.c */
void texture_leaves(float **o, int nch, int w, int h, rng_t *r);
void texture_noise_planes(float **o, int nch, int w, int h, uint64_t seed, double hurst);
void texture_text(float **o, int nch, int w, int h, rng_t *r);
void texture_periodic(float **o, int nch, int w, int h, double period, double angle, rng_t *r);
void flat_regions(float **o, int nch, int w, int h, long count, double size, rng_t *r, unsigned char *mask);
void texture_file(const char *path, float **o, int nch, int w, int h);

/* depth.c */
void depth_map(float *z, int w, int h, const char *shape, double znear, double zfar, long bands);

/* form.c */
void form_image(const float *o, const int32_t *kidx, int w, int h, float *const *kernels, int R, float *out,
                const char *what);
float **render_kernels(psf_model *m, long qlo, long nk, const int32_t *used, int R);
const double *psf_field(psf_model *m, long q);
void form_optics(psf_model *m, const float *o, const int32_t *kidx, long qlo, long nk, const int32_t *used,
                 int w, int h, int R1, long far_step, float *out, const char *what);

/* scene.c */
int cmd_scene(int argc, char **argv);

/* design.c */
int cmd_design(int argc, char **argv);

/* compare.c */
double pct(long a, long b);
double psnr_files(const char *img, const char *target, long margin);
int cmd_compare(int argc, char **argv);

/* montage.c */
int cmd_montage(int argc, char **argv);

/* png.c */
int cmd_png(int argc, char **argv);

/* evaluate.c */
int cmd_evaluate(int argc, char **argv);
#endif
