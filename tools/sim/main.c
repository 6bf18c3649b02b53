/*
 * dhpsf-sim — synthetic data for the double-helix PSF pipeline.
 *
 *   dhpsf-sim design   the phase-only CGH (Gauss-Laguerre start, multi-plane
 *                      Gerchberg-Saxton) and what a designer asks of it
 *   dhpsf-sim stack    point-source calibration stack (PGMs + stack.csv),
 *                      optionally one per colour channel
 *   dhpsf-sim scene    textured scene at known depth: coded image (grey, RGB
 *                      or Bayer), truth depth, all-in-focus target
 *   dhpsf-sim compare  depth error statistics, PSNR of a restored image
 *   dhpsf-sim evaluate per depth tile of `dhpsf --grid` against a scene's truth
 *   dhpsf-sim png      PGM/PPM/PFM -> PNG preview
 *
 * The PSF model lives behind psf_geometry / psf_support / psf_render /
 * psf_render_focus (section "PSF model"): everything else only sees rendered
 * kernels. The default model is Fourier optics of the designed element
 * (optics.c); --psf twolobe keeps two Gaussian lobes for quick tests.
 *
 * Coordinates: x = column (right), y = row (down), θ from +x towards +y,
 * pixel (i, j) has its centre at (x, y) = (i, j).
 */
#include "sim.h"

/* ------------------------------------------------------------------ main */

const char usage[] =
    "usage: dhpsf-sim COMMAND [options]      (docs/simulator.md)\n"
    "\n"
    "  design --out DIR     the phase-only CGH: DIR/cgh.pfm (phase, radians; reuse with --cgh),\n"
    "                       cgh.txt (parameters), cgh.pgm/.png (to look at), design.txt (the report),\n"
    "                       design.csv (per z and wavelength), psf_montage.png; reports rotation,\n"
    "                       lobe separation, the two main lobes' share of the energy\n"
    "        [--report-planes 33] [--wavelengths 625,540,465]\n"
    "\n"
    "  stack --out DIR      point-source calibration stack: DIR/psf_ZZZZ.Z.pgm (16 bit),\n"
    "                       DIR/stack.csv (file,z_mm), DIR/psf_truth.csv, DIR/params.txt\n"
    "        [--z0 950] [--z1 1050] [--step 5] [--size 128|WxH] [--frames 10]\n"
    "        [--photons 20000 per frame] [--background 5 photons/px] [--read-noise 2]\n"
    "        [--jitter 1 px: PSF centre within ±jitter of the image centre] [--seed 1]\n"
    "        [--wavelength NM | --channel R|G|B | --rgb (DIR/R, DIR/G, DIR/B, DIR/channels.csv)]\n"
    "        [--wavelengths 625,540,465 (R,G,B)]\n"
    "\n"
    "  scene --out DIR      DIR/coded.pgm|.ppm, truth_depth.pfm (mm), allfocus.pgm|.ppm (the lens\n"
    "                       without the CGH, every depth in focus), texture.pgm|.ppm, [flat.pgm],\n"
    "                       params.txt; with --bayer: coded.pgm is the mosaic, coded_demosaic.ppm its\n"
    "                       bilinear demosaic, coded_rgb.ppm what three sensors would record\n"
    "        [--size 512x512] [--texture leaves|noise|text|periodic|FILE.pgm|FILE.ppm]\n"
    "        [--shape steps|slant|sphere|FILE.pfm] [--bands 4 (steps)] [--z-near 960] [--z-far 1040]\n"
    "        [--flat K: K flat untextured rectangles, sides --flat-size 0.35 .. +0.15 of the short side]\n"
    "        [--period 16 --period-angle 20 (periodic)]\n"
    "        [--photons 1800 at full scale (SNR ~30 at mid grey)] [--background 0] [--read-noise 2]\n"
    "        [--contrast-lo 0.05] [--contrast-hi 0.95] [--hurst 0.4 (noise)] [--bits 8|10|12|16]\n"
    "        [--rgb] [--bayer RGGB] [--wavelength NM (grey)] [--wavelengths 625,540,465] [--seed 1]\n"
    "        [--near-radius 24 px (PSF exact per 0.5 mm step)] [--far-step 10 (far-field nodes, 0.5 mm)]\n"
    "\n"
    "  PSF model (design, stack, scene): [--psf optics|twolobe] (default optics)\n"
    "    optics: [--cgh DIR/cgh.pfm (a designed element; else one is designed for the run)]\n"
    "        [--lambda-design 550 nm] [--fnum 8.4] [--focal 83 mm] [--pixel 1.4 um] [--z-focus 1000 mm]\n"
    "        [--range-near 920 --range-far 1080 mm (design range)] [--nfft 256 (pupil sampling)]\n"
    "        [--rotation 170 deg over the range (sets the LG waist) | --waist W pupil radii]\n"
    "        [--theta-mid 90] [--gs-planes 9] [--gs-iters 40] [--gs-window 0.2] [--gs-push 1]\n"
    "        [--oversize 1.1]\n"
    "    twolobe: [--psf-za 950 --psf-tha 5 --psf-zb 1050 --psf-thb 175] θ linear, wrapped to [0,180);\n"
    "        [--psf-zref 1000 --psf-p0 7 --psf-dpdz 0.01] p = p0 + dpdz·(z − zref) px;\n"
    "        [--psf-sigma 1.3] lobe sd px\n"
    "\n"
    "  compare --truth T.pfm --depth D.pfm [--margin 0] [--band-mm 10]\n"
    "          --restored R.pgm|R.ppm|R.pfm --target A.pgm|A.ppm [--coded C] [--margin 16]\n"
    "                       depth error statistics and/or PSNR, one 'name value unit' per line\n"
    "\n"
    "  evaluate --scene DIR --grid G.pfm [--tile 128|NxM] [--q 4] [--restored R] [--coded C]\n"
    "          [--target A] [--span-tol 0.5 mm] [--flat-margin 16 px] [--margin 16 px]\n"
    "          [--tiles-out T.csv (one row per tile)]\n"
    "                       per depth tile of 'dhpsf --grid': valid share, accuracy of the tiles at\n"
    "                       one depth, flat tiles wrongly valid, PSNR against the all-in-focus image\n"
    "\n"
    "  png IN.pgm|IN.ppm|IN.pfm OUT.png [--range LO:HI]\n"
    "                       preview: PGM grey over [0, maxval], 1-channel PFM as a depth colour map\n";

int main(int argc, char **argv)
{
    if (argc < 2)
        die("missing command (design, stack, scene, compare, evaluate, png; see %s --help)", PROG);
    const char *cmd = argv[1];
    if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0) {
        fputs(usage, stdout);
        return 0;
    }
    for (int i = 2; i < argc; i++)
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            fputs(usage, stdout);
            return 0;
        }
    if (strcmp(cmd, "design") == 0)
        return cmd_design(argc, argv);
    if (strcmp(cmd, "stack") == 0)
        return cmd_stack(argc, argv);
    if (strcmp(cmd, "scene") == 0)
        return cmd_scene(argc, argv);
    if (strcmp(cmd, "compare") == 0)
        return cmd_compare(argc, argv);
    if (strcmp(cmd, "evaluate") == 0)
        return cmd_evaluate(argc, argv);
    if (strcmp(cmd, "png") == 0)
        return cmd_png(argc, argv);
    if (strcmp(cmd, "montage") == 0)
        return cmd_montage(argc, argv);
    die("unknown command '%s' (design, stack, scene, compare, evaluate, png, montage; see %s --help)", cmd, PROG);
    return 1;
}
