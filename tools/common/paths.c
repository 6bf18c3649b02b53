/* Paths, directories and whole-file reads. (toolutil.h) */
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

int tool_ends_with(const char *s, const char *suffix)
{
    size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}
