/* Strict number parsing for option values. (toolutil.h) */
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

int tool_is_pow2(long v)
{
    return v > 0 && (v & (v - 1)) == 0;
}
