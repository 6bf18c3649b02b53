/* Small helpers shared by the command-line tools. */
#ifndef DHPSF_TOOLS_TOOLUTIL_H
#define DHPSF_TOOLS_TOOLUTIL_H
#include <stddef.h>
#include "dhpsf/dhpsf.h"

/* Prints "PROG: message" on stderr and exits with status 1 (tools only). */
void tool_die(const char *prog, const char *fmt, ...);

/* "PROG: message" and a newline on stderr (one line, nothing else). */
void tool_report(const char *prog, const char *fmt, ...);

/* 1 if v is a power of two (1, 2, 4, ...). */
int tool_is_pow2(long v);

/* qsort comparison of floats, ascending (no NaN in the array). */
int tool_cmp_float(const void *a, const void *b);

/* Median of v[0..n) (sorted in place; no NaN), NaN when n == 0. */
double tool_median(float *v, size_t n);

/* 1 if s ends with suffix. */
int tool_ends_with(const char *s, const char *suffix);

/* malloc / calloc that end the program with "PROG: out of memory (N bytes)"
 * when the memory is not there (a size of 0 still returns a unique pointer). */
void *tool_xmalloc(const char *prog, size_t n);
void *tool_xcalloc(const char *prog, size_t n, size_t size);

/* Reads a calibration file — the text format or a binary blob (recognised
 * by its "DHPC" magic) — into *cb. 0, or -1 with "PATH[:LINE]: what" in err. */
#define TOOL_CAL_MAX_BYTES (4u << 20)
int tool_load_calib(const char *path, dhpsf_calib_buf *cb, char *err, size_t errlen);

/* Creates dir and its missing parents (mkdir -p); 0 if it exists as a
 * directory, else -1 with "DIR: what" in err. */
int tool_ensure_dir(const char *dir, char *err, size_t errlen);

/* "PROG: OPT: invalid value 'VAL' (expected WANT)" on stderr; returns -1. */
int tool_bad_value(const char *prog, const char *opt, const char *val, const char *want);

/* Strict number parsing: whole string must be a finite number in [lo, hi].
 * 0 on success, -1 otherwise. */
int tool_parse_int(const char *s, long lo, long hi, long *out);
int tool_parse_float(const char *s, double lo, double hi, double *out);

/* Reads a whole file into a malloc'd NUL-terminated buffer; refuses files
 * larger than maxbytes. 0 or -1 (err filled). */
int tool_read_file(const char *path, size_t maxbytes, char **buf, size_t *len, char *err, size_t errlen);

/* dir + "/" + name into out (cap bytes); name absolute -> name. 0 or -1 if too long. */
int tool_path_join(char *out, size_t cap, const char *dir, const char *name);

/* Directory part of path ("." if none) into out. */
void tool_dirname(char *out, size_t cap, const char *path);

/* Monotonic seconds. */
double tool_now(void);

/* 1 if stderr is a terminal (progress lines are shown only then). */
int tool_stderr_is_tty(void);
#endif
