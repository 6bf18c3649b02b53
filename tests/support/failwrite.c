/* A full disk for the output tests without mounting one (tests/cli/test_outputs.sh
 * falls back to it where a small tmpfs cannot be mounted):
 *   LD_PRELOAD=build/tests/failwrite.so FAILWRITE_DIR=/some/dir PROGRAM ...
 * makes every write() to a regular file below FAILWRITE_DIR fail with ENOSPC,
 * as a full file system does once its blocks are gone. Only calls through
 * the dynamic symbol are seen (the tools' outfile.c writes that way; stdio
 * inside the C library does not). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

ssize_t write(int fd, const void *buf, size_t n)
{
    static ssize_t (*real)(int, const void *, size_t);
    const char *dir = getenv("FAILWRITE_DIR");
    if (real == NULL)
        real = (ssize_t (*)(int, const void *, size_t))dlsym(RTLD_NEXT, "write");
    if (dir != NULL && *dir != '\0' && n > 0) {
        char link[64], path[PATH_MAX];
        struct stat st;
        ssize_t len;
        snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
        len = readlink(link, path, sizeof path - 1);
        if (len > 0 && fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) {
            path[len] = '\0';
            if (strncmp(path, dir, strlen(dir)) == 0) {
                errno = ENOSPC;
                return -1;
            }
        }
    }
    return real(fd, buf, n);
}
