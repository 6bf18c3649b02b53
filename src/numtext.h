/* Number <-> text without stdio, for the calibration format. */
#ifndef DHPSF_NUMTEXT_H
#define DHPSF_NUMTEXT_H
#include <stddef.h>
/* Writes v with 9 significant digits (enough to round-trip a float), plain
 * decimal notation for 1e-4 <= |v| < 1e9, else d.dddddddde±XX. Returns the
 * length written, or 0 if cap (including NUL) is too small. */
size_t dhpsf_fmt_float(char *out, size_t cap, float v);
size_t dhpsf_fmt_int(char *out, size_t cap, long v);
/* Reads the whole NUL-terminated s as a decimal number [+-]d[.d][(e|E)[+-]d]
 * (digits on at least one side of the point), whatever the C library's
 * locale says the decimal point is. Correctly rounded to double for up to 19
 * significant digits and |exponent| <= 22 (every number dhpsf_fmt_float
 * writes); otherwise within a few double ulps. Returns 0, or -1 when s is
 * not such a number. Overflow gives ±HUGE_VAL, underflow 0. */
int dhpsf_parse_double(const char *s, double *out);
/* [+-]digits, at most 18 digits, into *out; 0, or -1 when s is not that. */
int dhpsf_parse_long(const char *s, long *out);
#endif
