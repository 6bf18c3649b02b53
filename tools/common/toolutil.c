/* Small helpers shared by the command-line tools. */
#include "toolutil.h"
#include "dhpsf/calib_blob.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

void tool_die(const char *prog, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "%s: ", prog);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    exit(1);
}

int tool_is_pow2(long v)
{
    return v > 0 && (v & (v - 1)) == 0;
}

int tool_cmp_float(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

double tool_median(float *v, size_t n)
{
    if (n == 0)
        return NAN;
    qsort(v, n, sizeof *v, tool_cmp_float);
    /* the mean of two floats in double is exact, so one rounding to float
     * afterwards gives what float arithmetic would */
    return n % 2 ? v[n / 2] : 0.5 * ((double)v[n / 2 - 1] + v[n / 2]);
}

int tool_ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

void *tool_xmalloc(const char *prog, size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p)
        tool_die(prog, "out of memory (%zu bytes)", n);
    return p;
}

void *tool_xcalloc(const char *prog, size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size ? size : 1);
    if (!p)
        tool_die(prog, "out of memory (%zu x %zu bytes)", n, size);
    return p;
}

int tool_bad_value(const char *prog, const char *opt, const char *val, const char *want)
{
    tool_report(prog, "%s: invalid value '%s' (expected %s)", opt, val, want);
    return -1;
}

/* strtol/strtod accept leading blanks; a command-line value with them is
 * almost certainly a quoting mistake, so refuse it. */
static int starts_clean(const char *s)
{
    return s != NULL && s[0] != '\0' && !isspace((unsigned char)s[0]);
}

int tool_parse_int(const char *s, long lo, long hi, long *out)
{
    char *end;
    long v;
    if (!starts_clean(s))
        return -1;
    errno = 0;
    v = strtol(s, &end, 10);
    if (errno != 0 || *end != '\0' || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int tool_parse_float(const char *s, double lo, double hi, double *out)
{
    char *end;
    double v;
    if (!starts_clean(s))
        return -1;
    errno = 0;
    v = strtod(s, &end);
    if (errno != 0 || *end != '\0' || !isfinite(v) || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

int tool_read_file(const char *path, size_t maxbytes, char **buf, size_t *len, char *err, size_t errlen)
{
    FILE *f;
    char *data = NULL;
    size_t cap = 0, n = 0;

    *buf = NULL;
    *len = 0;
    f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -1;
    }
    /* Read in growing chunks rather than trusting a size from stat: works
     * for pipes and never allocates more than maxbytes + one chunk. */
    for (;;) {
        size_t got;
        if (n == cap) {
            size_t ncap = cap ? cap * 2 : 4096;
            char *p;
            if (ncap > maxbytes + 1)
                ncap = maxbytes + 1;
            if (ncap <= n) {
                snprintf(err, errlen, "%s: larger than %zu bytes", path, maxbytes);
                goto fail;
            }
            p = realloc(data, ncap + 1);
            if (p == NULL) {
                snprintf(err, errlen, "%s: out of memory", path);
                goto fail;
            }
            data = p;
            cap = ncap;
        }
        got = fread(data + n, 1, cap - n, f);
        n += got;
        if (n > maxbytes) {
            snprintf(err, errlen, "%s: larger than %zu bytes", path, maxbytes);
            goto fail;
        }
        if (got == 0) {
            if (ferror(f)) {
                snprintf(err, errlen, "%s: read error: %s", path, strerror(errno));
                goto fail;
            }
            break;
        }
    }
    fclose(f);
    if (data == NULL) {
        data = malloc(1);
        if (data == NULL) {
            snprintf(err, errlen, "%s: out of memory", path);
            return -1;
        }
    }
    data[n] = '\0';
    *buf = data;
    *len = n;
    return 0;
fail:
    free(data);
    fclose(f);
    return -1;
}

int tool_path_join(char *out, size_t cap, const char *dir, const char *name)
{
    int n;
    if (name[0] == '/' || dir == NULL || dir[0] == '\0' || strcmp(dir, ".") == 0)
        n = snprintf(out, cap, "%s", name);
    else if (dir[strlen(dir) - 1] == '/')
        n = snprintf(out, cap, "%s%s", dir, name);
    else
        n = snprintf(out, cap, "%s/%s", dir, name);
    return (n < 0 || (size_t)n >= cap) ? -1 : 0;
}

void tool_dirname(char *out, size_t cap, const char *path)
{
    const char *slash = strrchr(path, '/');
    size_t n;
    if (cap == 0)
        return;
    if (slash == NULL) {
        snprintf(out, cap, ".");
        return;
    }
    n = (size_t)(slash - path);
    if (n == 0)
        n = 1; /* "/file" lives in "/" */
    if (n >= cap)
        n = cap - 1;
    memcpy(out, path, n);
    out[n] = '\0';
}

double tool_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int tool_stderr_is_tty(void)
{
    return isatty(STDERR_FILENO);
}

void tool_report(const char *prog, const char *fmt, ...)
{
    va_list ap;
    fputs(prog, stderr);
    fputs(": ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

int tool_load_calib(const char *path, dhpsf_calib_buf *cb, char *err, size_t errlen)
{
    char *text;
    size_t len;
    int line = 0;
    dhpsf_err e;
    if (tool_read_file(path, TOOL_CAL_MAX_BYTES, &text, &len, err, errlen) != 0) return -1;
    if (len >= 4 && memcmp(text, "DHPC", 4) == 0) e = dhpsf_calib_blob_load(text, len, cb);
    else e = dhpsf_calib_parse(text, len, cb, &line);
    free(text);
    if (e == DHPSF_OK) return 0;
    if (line > 0) snprintf(err, errlen, "%s:%d: %s", path, line, dhpsf_strerror(e));
    else snprintf(err, errlen, "%s: %s", path, dhpsf_strerror(e));
    return -1;
}

int tool_ensure_dir(const char *dir, char *err, size_t errlen)
{
    char buf[4096];
    struct stat st;
    size_t i, n = strlen(dir);
    if (n == 0 || n >= sizeof buf) {
        snprintf(err, errlen, "%.64s%s: %s", dir, n ? "..." : "(empty directory name)",
                 strerror(n ? ENAMETOOLONG : ENOENT));
        return -1;
    }
    /* every parent first, as mkdir -p */
    memcpy(buf, dir, n + 1);
    for (i = 1; i <= n; i++) {
        char c = buf[i];
        if (c != '/' && c != '\0')
            continue;
        buf[i] = '\0';
        if (mkdir(buf, 0777) != 0 && errno != EEXIST) {
            snprintf(err, errlen, "%s: cannot create directory: %s", buf, strerror(errno));
            return -1;
        }
        buf[i] = c;
    }
    if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode)) {
        snprintf(err, errlen, "%s: not a directory", dir);
        return -1;
    }
    return 0;
}
