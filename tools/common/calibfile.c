/* A calibration file, text or blob, into a caller's buffer. (toolutil.h) */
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

int tool_load_calib(const char *path, dhpsf_calib_buf *cb, char *err, size_t errlen)
{
    char *text;
    size_t len;
    int line = 0;
    dhpsf_err e;
    if (tool_read_file(path, TOOL_CAL_MAX_BYTES, &text, &len, err, errlen) != 0) return -1;
    e = dhpsf_calib_load(text, len, cb, &line);
    free(text);
    if (e == DHPSF_OK) return 0;
    if (line > 0) snprintf(err, errlen, "%s:%d: %s", path, line, dhpsf_strerror(e));
    else snprintf(err, errlen, "%s: %s", path, dhpsf_strerror(e));
    return -1;
}
