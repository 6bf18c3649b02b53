/* The simulator's file and console helpers: directories, paths, images, progress. */
#include "sim.h"

void mkdir_p(const char *path)
{
    char err[4200];
    if (tool_ensure_dir(path, err, sizeof err) != 0)
        die("%s", err);
}

void join(char *out, size_t cap, const char *dir, const char *name)
{
    if (tool_path_join(out, cap, dir, name) != 0)
        die("path too long: %s/%s", dir, name);
}

/* The text files being written (outfile.h: renamed into place when
 * complete), found again by their stream. */
static outfile *writing[8];

FILE *xfopen(const char *path)
{
    char err[4200];
    size_t i;
    for (i = 0; i < sizeof writing / sizeof *writing && writing[i]; i++)
        ;
    if (i == sizeof writing / sizeof *writing)
        die("internal: too many files open for writing");
    writing[i] = xmalloc(sizeof **writing);
    if (outfile_open(writing[i], path, 0, err, sizeof err) != 0)
        die("%s", err);
    return writing[i]->f;
}

void xfclose(FILE *f, const char *path)
{
    char err[4200];
    size_t i;
    (void)path;
    for (i = 0; i < sizeof writing / sizeof *writing; i++)
        if (writing[i] && writing[i]->f == f) {
            outfile *o = writing[i];
            writing[i] = NULL;
            if (outfile_commit(o, err, sizeof err) != 0)
                die("%s", err);
            free(o);
            return;
        }
    die("internal: %s was not opened by xfopen", path);
}

/* Progress on stderr, only for a terminal and only once a step has run for
 * half a second (short steps stay quiet). done == total ends the step. */
void progress(const char *what, long done, long total)
{
    static int tty = -1, shown = 0;
    static const char *step = NULL;
    static double t0 = 0.0;
    if (tty < 0)
        tty = tool_stderr_is_tty();
    if (!tty || total <= 0)
        return;
    if (what != step) {
        step = what;
        t0 = tool_now();
        shown = 0;
    }
    if (done >= total) {
        if (shown)
            fprintf(stderr, "\r%*s\r", (int)strlen(what) + 6, "");
        step = NULL;
        shown = 0;
    } else if (tool_now() - t0 >= 0.5) {
        fprintf(stderr, "\r%s: %3ld%%", what, done * 100 / total);
        shown = 1;
    }
    fflush(stderr);
}

/* Half-sample mirror: ... 1 0 | 0 1 2 ... n-1 | n-1 n-2 ... */
int mirror(int i, int n)
{
    int period = 2 * n;
    i %= period;
    if (i < 0)
        i += period;
    return i < n ? i : period - 1 - i;
}

/* Planar float channels (1 or 3) to a PGM/PPM, rounded and clamped to
 * [0, maxval]. */
void write_pnm(const char *path, float *const *planes, int nch, int w, int h, int maxval)
{
    img_t img;
    char err[512];
    if (img_alloc(&img, w, h, nch, maxval, err, sizeof err) != 0)
        die("%s", err);
    size_t n = (size_t)w * (size_t)h;
    for (int c = 0; c < nch; c++)
        for (size_t i = 0; i < n; i++) {
            double v = floor(planes[c][i] + 0.5);
            if (!(v > 0.0))
                v = 0.0;
            if (v > maxval)
                v = maxval;
            size_t k = i * (size_t)nch + (size_t)c;
            if (img.bytes == 1)
                ((uint8_t *)img.data)[k] = (uint8_t)v;
            else
                ((uint16_t *)img.data)[k] = (uint16_t)v;
        }
    if (img_write_pnm(path, &img, err, sizeof err) != 0)
        die("%s", err);
    img_free(&img);
}

void write_pgm(const char *path, const float *dn, int w, int h, int maxval)
{
    float *p[1] = {(float *)dn};
    write_pnm(path, p, 1, w, h, maxval);
}

void read_pnm(const char *path, img_t *img)
{
    char err[512];
    if (img_read_pnm(path, img, err, sizeof err) != 0)
        die("%s", err);
}

void read_pfm1(const char *path, float **data, int *w, int *h)
{
    char err[512];
    int c;
    if (pfm_read(path, data, w, h, &c, err, sizeof err) != 0)
        die("%s", err);
    if (c != 1)
        die("%s: expected a 1-channel PFM, got %d channels", path, c);
}

