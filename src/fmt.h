/* Number <-> text without stdio, for the calibration format. */
#ifndef DHPSF_FMT_H
#define DHPSF_FMT_H
#include <stddef.h>
/* Writes v with 9 significant digits (enough to round-trip a float), plain
 * decimal notation for 1e-4 <= |v| < 1e9, else d.dddddddde±XX. Returns the
 * length written, or 0 if cap (including NUL) is too small. */
size_t dhpsf_fmt_float(char *out, size_t cap, float v);
size_t dhpsf_fmt_int(char *out, size_t cap, long v);
#endif
