/* Point-source calibration stacks with known per-colour θ(z), p(z), for
 * tests/cli/test_calib_rgb.sh: two pixel-integrated Gaussian lobes per colour on
 * a flat background with mild deterministic noise, 16 bit.
 *
 *   calib_rgb_gen DIR
 *
 * writes DIR/rgb/psf_K.ppm + DIR/rgb/stack.csv (all colours in one image),
 * DIR/{R,G,B}/psf_K.pgm + stack.csv (each colour's plane of the same
 * images, identical samples), DIR/channels.csv (the index dhpsf-sim writes)
 * and DIR/truth.txt ("z thR pR thG pG thB pB", θ in [0, 180)). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define S 112
#define NZ 21
#define PI 3.14159265358979323846

static double theta_of(int c, double z)
{
    const double off[3] = {-4.0, 0.0, 5.0}, k[3] = {1.55, 1.6, 1.65};
    double u = z - 1000.0, t = 90.0 + off[c] + k[c] * u + 0.0015 * u * u;
    return t - 180.0 * floor(t / 180.0);
}
static double p_of(int c, double z)
{
    const double p0[3] = {7.6, 7.0, 6.5};
    return p0[c] + 0.006 * (z - 1000.0);
}
static const double sigma_of[3] = {1.45, 1.3, 1.2};

/* ∫ over the pixel [i-½, i+½] of a unit Gaussian at m, sd s */
static double cell(double i, double m, double s)
{
    return 0.5 * (erf((i + 0.5 - m) / (s * sqrt(2.0))) - erf((i - 0.5 - m) / (s * sqrt(2.0))));
}

static void render(double *img, int c, double z)
{
    double th = theta_of(c, z) * PI / 180.0, p = p_of(c, z), s = sigma_of[c];
    double cx = 55.3, cy = 56.6, gx[2][S], gy[2][S];
    int l, x, y;
    for (l = 0; l < 2; l++) {
        double sg = l ? -1.0 : 1.0, mx = cx + sg * p * cos(th), my = cy + sg * p * sin(th);
        for (x = 0; x < S; x++) gx[l][x] = cell(x, mx, s);
        for (y = 0; y < S; y++) gy[l][y] = cell(y, my, s);
    }
    for (y = 0; y < S; y++)
        for (x = 0; x < S; x++) img[y * S + x] = 200.0 + 30000.0 * (gx[0][x] * gy[0][y] + gx[1][x] * gy[1][y]);
}

static unsigned rng = 2024u;
static double noise(void)
{
    double a = 0;
    int k;
    for (k = 0; k < 4; k++) {
        rng = rng * 1664525u + 1013904223u;
        a += (rng >> 8) / 16777216.0 - 0.5;
    }
    return a * 2.0 * sqrt(3.0); /* sd ≈ 2 counts */
}

static FILE *xopen(const char *dir, const char *name)
{
    char path[2048];
    FILE *f;
    if (strlen(dir) + strlen(name) + 2 > sizeof path) {
        fputs("calib_rgb_gen: path too long\n", stderr);
        exit(1);
    }
    memcpy(path, dir, strlen(dir));
    path[strlen(dir)] = '/';
    memcpy(path + strlen(dir) + 1, name, strlen(name) + 1);
    f = fopen(path, "wb");
    if (!f) {
        perror(path);
        exit(1);
    }
    return f;
}

static void put16(FILE *f, unsigned v)
{
    fputc((int)(v >> 8), f);
    fputc((int)(v & 255u), f);
}

int main(int argc, char **argv)
{
    static double img[3][S * S];
    char sub[4][1024], name[64];
    FILE *csv[4], *truth, *idx;
    const char *tag[3] = {"R", "G", "B"};
    int k, c, i;
    if (argc != 2) {
        fputs("usage: calib_rgb_gen DIR (DIR/rgb, DIR/R, DIR/G, DIR/B must exist)\n", stderr);
        return 2;
    }
    if (strlen(argv[1]) > 1000) {
        fputs("calib_rgb_gen: path too long\n", stderr);
        return 1;
    }
    sprintf(sub[3], "%s/rgb", argv[1]);
    for (c = 0; c < 3; c++) sprintf(sub[c], "%s/%s", argv[1], tag[c]);
    for (c = 0; c < 4; c++) {
        csv[c] = xopen(sub[c], "stack.csv");
        fputs("file,z_mm\n", csv[c]);
    }
    truth = xopen(argv[1], "truth.txt");
    idx = xopen(argv[1], "channels.csv");
    fputs("channel,lambda_nm,stack\nR,625,R/stack.csv\nG,540,G/stack.csv\nB,465,B/stack.csv\n", idx);
    fclose(idx);
    for (k = 0; k < NZ; k++) {
        double z = 950.0 + 5.0 * k;
        unsigned short q[3][S * S];
        FILE *f;
        for (c = 0; c < 3; c++) {
            render(img[c], c, z);
            for (i = 0; i < S * S; i++) {
                double v = img[c][i] + noise();
                q[c][i] = (unsigned short)(v < 0 ? 0 : v > 65535 ? 65535 : floor(v + 0.5));
            }
        }
        snprintf(name, sizeof name, "psf_%02d.ppm", k);
        f = xopen(sub[3], name);
        fprintf(f, "P6\n%d %d\n65535\n", S, S);
        for (i = 0; i < S * S; i++)
            for (c = 0; c < 3; c++) put16(f, q[c][i]);
        fclose(f);
        fprintf(csv[3], "%s,%g\n", name, z);
        for (c = 0; c < 3; c++) {
            snprintf(name, sizeof name, "psf_%02d.pgm", k);
            f = xopen(sub[c], name);
            fprintf(f, "P5\n%d %d\n65535\n", S, S);
            for (i = 0; i < S * S; i++) put16(f, q[c][i]);
            fclose(f);
            fprintf(csv[c], "%s,%g\n", name, z);
        }
        fprintf(truth, "%g", z);
        for (c = 0; c < 3; c++) fprintf(truth, " %.6f %.6f", theta_of(c, z), p_of(c, z));
        fputc('\n', truth);
    }
    for (c = 0; c < 4; c++) fclose(csv[c]);
    fclose(truth);
    return 0;
}
