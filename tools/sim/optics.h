/* Fourier optics of a camera with a double-helix CGH in its aperture stop
 * (docs/algorithm.md §1): the phase element's design (Gauss-Laguerre start,
 * multi-plane Gerchberg-Saxton) and the PSF at any distance and wavelength,
 * sampled one PSF sample per sensor pixel. A tool module: it allocates. */
#ifndef DHPSF_TOOLS_OPTICS_H
#define DHPSF_TOOLS_OPTICS_H

#include <stdio.h>

#include "cfft.h"

/* The camera and the design goals. Lengths in the units the names say. */
typedef struct {
    double lambda_nm; /* design wavelength: the element is a full 2π wave here */
    double fnum;      /* working F-number of the lens (image side) */
    double focal_mm;  /* focal length; aperture radius a = focal/(2·fnum) */
    double pixel_um;  /* sensor pixel pitch */
    double z0_mm;     /* object distance in focus */
    double znear_mm;  /* design depth range */
    double zfar_mm;
    int nfft;             /* pupil sampling: FFT size; pupil diameter = nfft·pixel/(λ·fnum) samples */
    int planes;           /* Gerchberg-Saxton defocus planes across the range */
    int iters;            /* Gerchberg-Saxton iterations */
    double waist;         /* LG waist / pupil radius; 0 = chosen to give `rotation_deg` */
    double rotation_deg;  /* wanted rotation of the lobe pair over the design range */
    double theta_mid_deg; /* lobe orientation at the middle of the range */
    double window;        /* GS window: target intensity ≥ window·peak (then dilated 1 px) */
    double push;          /* GS energy asked for inside the window: its own + push·(the rest), [0, 1] */
    double oversize;      /* element radius / pupil radius (the phase is kept out to here) */
} optics_params;

void optics_defaults(optics_params *op);

/* Aperture radius a in mm. */
double optics_aperture_mm(const optics_params *op);

/* Pupil radius in samples of an nfft grid at wavelength lambda_nm. */
double optics_pupil_radius(const optics_params *op, int nfft, double lambda_nm);

/* Defocus phase at the pupil edge, radians: 2π·W20/λ with W20 = (a²/2)(1/z0 − 1/z). */
double optics_defocus_rad(const optics_params *op, double z_mm, double lambda_nm);

/* A designed element: its phase at the design wavelength on the design grid. */
typedef struct {
    optics_params op;
    int n;         /* design grid (= op.nfft) */
    double radius; /* pupil radius in samples at the design wavelength */
    double waist;  /* the LG waist used, in pupil radii */
    float *phase;  /* n×n, radians in [0, 2π) within oversize·radius, 0 beyond; row-major,
                      centre at (n/2, n/2), x = column, y = row */
} cgh_t;

/* Summary of a design, in the terms a designer asks for. */
typedef struct {
    double rotation_deg; /* unwrapped θ(zfar) − θ(znear) at the design wavelength */
    double rate_deg_mm;  /* dθ/dz at z0 */
    double lin_rms_deg;  /* RMS deviation of θ(z) from its straight-line fit */
    double sep_focus_px; /* lobe separation 2p at z0 */
    double sep_min_px, sep_max_px;
    double share_focus; /* energy share in the two main lobes at z0 */
    double share_min, share_mean;
    double clear_share;      /* the same measure for a clear pupil in focus (one Airy disc) */
    double peak_ratio_min;   /* brightest DH-PSF pixel over the clear focus PSF's, worst z */
    double gs_start, gs_end; /* mean share of energy inside the GS windows, first/last iteration */
    double seconds;
} cgh_report;

/*
 * Designs the element for op. progress (may be NULL) is called with
 * (done, total) during the iterations. 0 on success; -1 with a message in err.
 */
int cgh_design(cgh_t *c, const optics_params *op, void (*progress)(long done, long total), cgh_report *rep, char *err,
               size_t errlen);
void cgh_free(cgh_t *c);

/* Fills the geometry fields of rep (rotation, separation, lobe shares, peak
 * ratio) from nz PSFs across the design range at lambda_nm; one CSV row per z
 * to csv when not NULL. The GS fields are left as they are. 0 or -1 (err). */
int cgh_evaluate(const cgh_t *c, double lambda_nm, int nz, cgh_report *rep, FILE *csv, char *err, size_t errlen);

/* The element as files: PATH.pfm (phase, radians, float), PATH.txt (every
 * parameter, key value per line), PATH.pgm (phase 0..2π as grey 0..255).
 * `path` is the .pfm name; the others share its stem. 0 or -1 (err). */
int cgh_save(const cgh_t *c, const char *pfm_path, const cgh_report *rep, char *err, size_t errlen);
int cgh_load(cgh_t *c, const char *pfm_path, char *err, size_t errlen);

/* The pupil of the lens at one wavelength: with the element (its phase scaled
 * by λ_design/λ, as a thin element's is) or clear. */
typedef struct {
    int n;
    double lambda_nm, radius;
    int row_lo, row_hi; /* rows the pupil touches */
    cpx *field;         /* n×n: transmission inside the pupil, 0 outside */
    double *rho2;       /* n×n: (r/radius)² */
    cpx *work;          /* n×n scratch */
    cfft_plan plan;
    const optics_params *op;
} pupil_t;

/* cgh == NULL gives the clear pupil. 0 or -1 (err). */
int pupil_init(pupil_t *p, const optics_params *op, const cgh_t *cgh, int nfft, double lambda_nm, char *err,
               size_t errlen);
void pupil_free(pupil_t *p);

/*
 * Intensity PSF of a point at distance z_mm: out is n×n, centred at
 * (n/2 + dx, n/2 + dy) (|dx|, |dy| ≤ n/4, sub-pixel shifts by the shift
 * theorem), summing to 1 over the n×n field.
 */
void pupil_psf(pupil_t *p, double z_mm, double dx, double dy, double *out);

/* Lobe pair of a centred PSF (n×n, centre n/2): θ in [0, 180) and p, from the
 * brightest pixel within rmax of the centre, refined to the centroid of the
 * lobe's upper half. */
void psf_lobes(const double *psf, int n, double rmax, double *theta_deg, double *p_px);

/* Share of the PSF in discs of radius r around ±(p cos θ, p sin θ). */
double psf_lobe_share(const double *psf, int n, double theta_deg, double p_px, double r);

#endif
