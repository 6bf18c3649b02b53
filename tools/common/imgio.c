/* PGM/PPM (P5/P6) and PFM files for the tools. Readers are strict: a file
 * that is not exactly what its header claims is refused with a message
 * naming the path and the problem, never half-read. */
#include "imgio.h"
#include "outfile.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Header numbers larger than this are garbage whatever the limits say;
 * stopping here also keeps the accumulation far from overflow. */
#define HDR_NUM_MAX 999999999L

static int host_is_le(void)
{
    uint16_t one = 1;
    unsigned char b;
    memcpy(&b, &one, 1);
    return b == 1;
}

static int is_ws(int c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

/* Skips whitespace and, if allowed, '#' comments running to the end of the
 * line. Returns the first other character (or EOF), left unread. */
static int skip_space(FILE *f, int comments)
{
    int c;
    for (;;) {
        c = getc(f);
        if (c == '#' && comments) {
            while (c != '\n' && c != '\r' && c != EOF)
                c = getc(f);
            continue;
        }
        if (!is_ws(c))
            break;
    }
    if (c != EOF)
        ungetc(c, f);
    return c;
}

/* One unsigned decimal header field. The number must end at whitespace (or
 * a comment, when allowed) so "12x" is refused instead of read as 12. */
static int read_field(FILE *f, const char *path, const char *what, int comments, long *out,
                      char *err, size_t errlen)
{
    long v = 0;
    int c = skip_space(f, comments), digits = 0;
    if (c == EOF) {
        snprintf(err, errlen, "%s: header ends before the %s", path, what);
        return -1;
    }
    while ((c = getc(f)) >= '0' && c <= '9') {
        if (v > HDR_NUM_MAX / 10) {
            snprintf(err, errlen, "%s: %s in header is absurdly large", path, what);
            return -1;
        }
        v = v * 10 + (c - '0');
        digits++;
    }
    if (digits == 0) {
        if (c == '-')
            snprintf(err, errlen, "%s: negative %s in header", path, what);
        else
            snprintf(err, errlen, "%s: %s in header is not a number", path, what);
        return -1;
    }
    if (c == EOF) {
        snprintf(err, errlen, "%s: header ends inside the %s", path, what);
        return -1;
    }
    if (!(is_ws(c) || (comments && c == '#'))) {
        snprintf(err, errlen, "%s: %s in header is not a number (stray character after digits)", path,
                 what);
        return -1;
    }
    ungetc(c, f);
    *out = v;
    return 0;
}

static int check_dims(const char *path, long w, long h, char *err, size_t errlen)
{
    if (w == 0 || h == 0) {
        snprintf(err, errlen, "%s: zero image size (%ldx%ld)", path, w, h);
        return -1;
    }
    if (w > IMG_MAX_DIM || h > IMG_MAX_DIM) {
        snprintf(err, errlen, "%s: image size %ldx%ld exceeds the limit of %d per side", path, w, h,
                 IMG_MAX_DIM);
        return -1;
    }
    if ((unsigned long long)w * (unsigned long long)h > IMG_MAX_PIXELS) {
        snprintf(err, errlen, "%s: image size %ldx%ld exceeds the limit of %u pixels", path, w, h,
                 IMG_MAX_PIXELS);
        return -1;
    }
    return 0;
}

/* The single whitespace byte that separates a header from binary data:
 * skipping more would eat pixel values that happen to look like blanks. */
static int end_header(FILE *f, const char *path, char *err, size_t errlen)
{
    int c = getc(f);
    if (!is_ws(c)) {
        snprintf(err, errlen, "%s: %s after the header", path,
                 c == EOF ? "no pixel data" : "no whitespace");
        return -1;
    }
    return 0;
}

static int read_data(FILE *f, const char *path, void *dst, size_t nbytes, char *err, size_t errlen)
{
    size_t got = fread(dst, 1, nbytes, f);
    if (got != nbytes) {
        if (ferror(f))
            snprintf(err, errlen, "%s: read error: %s", path, strerror(errno));
        else
            snprintf(err, errlen, "%s: truncated pixel data (%zu of %zu bytes)", path, got, nbytes);
        return -1;
    }
    return 0;
}

static int read_magic(FILE *f, const char *path, char m[2], char *err, size_t errlen)
{
    int a = getc(f), b;
    if (a == EOF) {
        if (ferror(f))
            snprintf(err, errlen, "%s: read error: %s", path, strerror(errno));
        else
            snprintf(err, errlen, "%s: empty file", path);
        return -1;
    }
    b = getc(f);
    m[0] = (char)a;
    m[1] = (char)(b == EOF ? 0 : b);
    return 0;
}

int img_alloc(img_t *img, int width, int height, int channels, int maxval, char *err, size_t errlen)
{
    size_t n;
    memset(img, 0, sizeof *img);
    if (width <= 0 || height <= 0 || width > IMG_MAX_DIM || height > IMG_MAX_DIM ||
        (unsigned long long)width * (unsigned long long)height > IMG_MAX_PIXELS ||
        (channels != 1 && channels != 3) || maxval < 1 || maxval > 65535) {
        snprintf(err, errlen, "image %dx%dx%d maxval %d: unsupported size or format", width, height,
                 channels, maxval);
        return -1;
    }
    img->bytes = maxval < 256 ? 1 : 2;
    n = (size_t)width * (size_t)height * (size_t)channels;
    img->data = calloc(n, (size_t)img->bytes);
    if (img->data == NULL) {
        snprintf(err, errlen, "image %dx%d: out of memory", width, height);
        return -1;
    }
    img->width = width;
    img->height = height;
    img->channels = channels;
    img->maxval = maxval;
    return 0;
}

void img_free(img_t *img)
{
    if (img != NULL) {
        free(img->data);
        img->data = NULL;
    }
}

static int read_pnm_stream(FILE *f, const char *path, img_t *img, char *err, size_t errlen)
{
    char m[2] = {0, 0};
    long w, h, maxval;
    int channels;
    size_t n, i;

    if (read_magic(f, path, m, err, errlen) != 0)
        return -1;
    if (m[0] == 'P' && (m[1] == '5' || m[1] == '6')) {
        channels = m[1] == '5' ? 1 : 3;
    } else if (m[0] == 'P' && (m[1] == '2' || m[1] == '3')) {
        snprintf(err, errlen, "%s: plain (ASCII) P%c netpbm is not supported; use binary P5/P6", path,
                 m[1]);
        return -1;
    } else {
        snprintf(err, errlen, "%s: not a binary PGM/PPM file (magic is not P5 or P6)", path);
        return -1;
    }
    if (!is_ws(getc(f))) {
        snprintf(err, errlen, "%s: header ends or is malformed after the magic number", path);
        return -1;
    }
    if (read_field(f, path, "width", 1, &w, err, errlen) != 0 ||
        read_field(f, path, "height", 1, &h, err, errlen) != 0 ||
        check_dims(path, w, h, err, errlen) != 0 ||
        read_field(f, path, "maxval", 1, &maxval, err, errlen) != 0)
        return -1;
    if (maxval < 1 || maxval > 65535) {
        snprintf(err, errlen, "%s: maxval %ld outside 1..65535", path, maxval);
        return -1;
    }
    if (end_header(f, path, err, errlen) != 0)
        return -1;
    if (img_alloc(img, (int)w, (int)h, channels, (int)maxval, err, errlen) != 0) {
        snprintf(err, errlen, "%s: %ldx%ld image: out of memory", path, w, h);
        return -1;
    }
    n = (size_t)w * (size_t)h * (size_t)channels;
    if (read_data(f, path, img->data, n * (size_t)img->bytes, err, errlen) != 0)
        goto fail;
    if (img->bytes == 2) {
        /* Big-endian in the file, host order in memory. */
        unsigned char *b = img->data;
        uint16_t *s = img->data;
        for (i = 0; i < n; i++) {
            uint16_t v = (uint16_t)((b[2 * i] << 8) | b[2 * i + 1]);
            s[i] = v;
            if (v > maxval)
                break;
        }
    } else {
        const unsigned char *b = img->data;
        for (i = 0; i < n && b[i] <= maxval; i++)
            ;
    }
    if (i < n) {
        snprintf(err, errlen, "%s: sample %zu exceeds maxval %ld", path, i, maxval);
        goto fail;
    }
    return 0;
fail:
    img_free(img);
    return -1;
}

int img_read_pnm(const char *path, img_t *img, char *err, size_t errlen)
{
    FILE *f;
    int rc;
    memset(img, 0, sizeof *img);
    f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    rc = read_pnm_stream(f, path, img, err, errlen);
    fclose(f);
    return rc;
}

/* Samples in, one row of file bytes out: rows keep memory bounded for any
 * image size and handle the 16-bit byte order in one place. */
static int write_pnm_rows(FILE *f, const img_t *img, const float *fdata, float lo, float hi)
{
    size_t rowlen = (size_t)img->width * (size_t)img->channels;
    unsigned char *row = malloc(rowlen * (size_t)img->bytes);
    float scale = (hi > lo) ? (float)img->maxval / (hi - lo) : 0.0f;
    int y, ok = 1;
    if (row == NULL)
        return -1;
    for (y = 0; y < img->height && ok; y++) {
        size_t i;
        for (i = 0; i < rowlen; i++) {
            size_t k = (size_t)y * rowlen + i;
            unsigned v;
            if (fdata != NULL) {
                float s = (fdata[k] - lo) * scale;
                /* NaN fails both comparisons and lands on 0. */
                if (!(s > 0.0f))
                    v = 0;
                else if (s >= (float)img->maxval)
                    v = (unsigned)img->maxval;
                else
                    v = (unsigned)lrintf(s);
            } else if (img->bytes == 2) {
                v = ((const uint16_t *)img->data)[k];
            } else {
                v = ((const unsigned char *)img->data)[k];
            }
            if (img->bytes == 2) {
                row[2 * i] = (unsigned char)(v >> 8);
                row[2 * i + 1] = (unsigned char)(v & 0xff);
            } else {
                row[i] = (unsigned char)v;
            }
        }
        ok = fwrite(row, (size_t)img->bytes, rowlen, f) == rowlen;
    }
    free(row);
    return ok ? 0 : -1;
}

static int write_pnm_any(const char *path, const img_t *img, const float *fdata, float lo, float hi,
                         char *err, size_t errlen)
{
    outfile o;
    if (outfile_open(&o, path, 0, err, errlen) != 0)
        return -1;
    fprintf(o.f, "P%c\n%d %d\n%d\n", img->channels == 3 ? '6' : '5', img->width, img->height,
            img->maxval);
    if (write_pnm_rows(o.f, img, fdata, lo, hi) != 0 && o.err == 0) {
        outfile_abort(&o);
        snprintf(err, errlen, "%s: out of memory", path);
        return -1;
    }
    return outfile_commit(&o, err, errlen);
}

int img_write_pnm(const char *path, const img_t *img, char *err, size_t errlen)
{
    if (img == NULL || img->data == NULL || (img->channels != 1 && img->channels != 3) ||
        img->width <= 0 || img->height <= 0 || img->maxval < 1 || img->maxval > 65535 ||
        img->bytes != (img->maxval < 256 ? 1 : 2)) {
        snprintf(err, errlen, "%s: invalid image to write", path);
        return -1;
    }
    return write_pnm_any(path, img, NULL, 0.0f, 0.0f, err, errlen);
}

int img_write_pnm_float(const char *path, const float *data, int width, int height, int channels,
                        float lo, float hi, int maxval, char *err, size_t errlen)
{
    img_t shape;
    if (data == NULL || width <= 0 || height <= 0 || (channels != 1 && channels != 3) ||
        maxval < 1 || maxval > 65535 || !(hi > lo)) {
        snprintf(err, errlen, "%s: invalid image to write", path);
        return -1;
    }
    /* Only the geometry is used; the samples come from data. */
    shape.width = width;
    shape.height = height;
    shape.channels = channels;
    shape.maxval = maxval;
    shape.bytes = maxval < 256 ? 1 : 2;
    shape.data = NULL;
    return write_pnm_any(path, &shape, data, lo, hi, err, errlen);
}

/* ------------------------------------------------------------------ PFM */

static void swap4(unsigned char *b)
{
    unsigned char t = b[0];
    b[0] = b[3];
    b[3] = t;
    t = b[1];
    b[1] = b[2];
    b[2] = t;
}

int pfm_write(const char *path, const float *data, int width, int height, int channels, char *err,
              size_t errlen)
{
    outfile o;
    size_t rowlen = (size_t)width * (size_t)channels;
    unsigned char *row;
    int y, swap = !host_is_le();

    if (data == NULL || width <= 0 || height <= 0 || (channels != 1 && channels != 3)) {
        snprintf(err, errlen, "%s: invalid PFM to write", path);
        return -1;
    }
    row = malloc(rowlen * 4);
    if (row == NULL) {
        snprintf(err, errlen, "%s: out of memory", path);
        return -1;
    }
    if (outfile_open(&o, path, 0, err, errlen) != 0) {
        free(row);
        return -1;
    }
    /* Negative scale = little endian, the byte order nearly every reader expects. */
    fprintf(o.f, "P%c\n%d %d\n-1.0\n", channels == 3 ? 'F' : 'f', width, height);
    for (y = height - 1; y >= 0 && o.err == 0; y--) {
        memcpy(row, data + (size_t)y * rowlen, rowlen * 4);
        if (swap) {
            size_t i;
            for (i = 0; i < rowlen; i++)
                swap4(row + 4 * i);
        }
        (void)fwrite(row, 4, rowlen, o.f); /* a short write is the commit's error */
    }
    free(row);
    return outfile_commit(&o, err, errlen);
}

/* The scale field is a real number whose sign gives the byte order. */
static int read_scale(FILE *f, const char *path, double *scale, char *err, size_t errlen)
{
    char tok[64];
    size_t n = 0;
    int c = skip_space(f, 0);
    char *end;
    while ((c = getc(f)) != EOF && !is_ws(c)) {
        if (n + 1 >= sizeof tok) {
            snprintf(err, errlen, "%s: PFM scale field is too long", path);
            return -1;
        }
        tok[n++] = (char)c;
    }
    tok[n] = '\0';
    if (c != EOF)
        ungetc(c, f);
    *scale = strtod(tok, &end);
    if (n == 0 || *end != '\0' || !isfinite(*scale) || *scale == 0.0) {
        snprintf(err, errlen, "%s: PFM scale field '%s' is not a non-zero number", path, tok);
        return -1;
    }
    return 0;
}

static int read_pfm_stream(FILE *f, const char *path, float **data, int *width, int *height,
                           int *channels, char *err, size_t errlen)
{
    char m[2] = {0, 0};
    long w, h;
    double scale;
    int ch, y, swap;
    size_t rowlen, i;
    float *buf;

    if (read_magic(f, path, m, err, errlen) != 0)
        return -1;
    if (m[0] != 'P' || (m[1] != 'f' && m[1] != 'F')) {
        snprintf(err, errlen, "%s: not a PFM file (magic is not Pf or PF)", path);
        return -1;
    }
    ch = m[1] == 'F' ? 3 : 1;
    if (!is_ws(getc(f))) {
        snprintf(err, errlen, "%s: header ends or is malformed after the magic number", path);
        return -1;
    }
    if (read_field(f, path, "width", 0, &w, err, errlen) != 0 ||
        read_field(f, path, "height", 0, &h, err, errlen) != 0 ||
        check_dims(path, w, h, err, errlen) != 0 ||
        read_scale(f, path, &scale, err, errlen) != 0 || end_header(f, path, err, errlen) != 0)
        return -1;
    rowlen = (size_t)w * (size_t)ch;
    buf = malloc(rowlen * (size_t)h * sizeof *buf);
    if (buf == NULL) {
        snprintf(err, errlen, "%s: %ldx%ld PFM: out of memory", path, w, h);
        return -1;
    }
    if (read_data(f, path, buf, rowlen * (size_t)h * 4, err, errlen) != 0) {
        free(buf);
        return -1;
    }
    /* File rows run bottom to top; memory runs top to bottom. */
    {
        float *tmp = malloc(rowlen * sizeof *tmp);
        if (tmp == NULL) {
            free(buf);
            snprintf(err, errlen, "%s: out of memory", path);
            return -1;
        }
        for (y = 0; y < (int)h / 2; y++) {
            float *a = buf + (size_t)y * rowlen, *b = buf + (size_t)(h - 1 - y) * rowlen;
            memcpy(tmp, a, rowlen * sizeof *tmp);
            memcpy(a, b, rowlen * sizeof *tmp);
            memcpy(b, tmp, rowlen * sizeof *tmp);
        }
        free(tmp);
    }
    swap = (scale < 0.0) != host_is_le();
    if (swap) {
        unsigned char *b = (unsigned char *)buf;
        for (i = 0; i < rowlen * (size_t)h; i++)
            swap4(b + 4 * i);
    }
    *data = buf;
    *width = (int)w;
    *height = (int)h;
    *channels = ch;
    return 0;
}

int pfm_read(const char *path, float **data, int *width, int *height, int *channels, char *err,
             size_t errlen)
{
    FILE *f;
    int rc;
    *data = NULL;
    f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    rc = read_pfm_stream(f, path, data, width, height, channels, err, errlen);
    fclose(f);
    return rc;
}
