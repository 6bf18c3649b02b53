/* Allocation that ends the program when memory is short. (toolutil.h) */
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
