/* The core may not use stdio (firmware links without it), so the
 * calibration writer formats numbers itself, and reads them without strtod:
 * strtod follows LC_NUMERIC, so a host program in a comma-decimal locale
 * (de_DE) would reject every table. 9 significant digits are what a float
 * needs to read back bit-identically. */
#include <math.h>
#include "numtext.h"

size_t dhpsf_fmt_int(char *out, size_t cap, long v)
{
    char tmp[24];
    size_t n = 0, k = 0;
    unsigned long u = (v < 0) ? 0ul - (unsigned long)v : (unsigned long)v;
    do { tmp[n++] = (char)('0' + (int)(u % 10u)); u /= 10u; } while (u && n < sizeof tmp);
    if (n + (v < 0) + 1 > cap) return 0;
    if (v < 0) out[k++] = '-';
    while (n) out[k++] = tmp[--n];
    out[k] = '\0';
    return k;
}

size_t dhpsf_fmt_float(char *out, size_t cap, float fv)
{
    char dig[12];
    char buf[40];
    size_t k = 0, i;
    double v = (double)fv, a, scaled;
    int e, nd = 9, point, last;
    unsigned long long mant;
    if (v != v) { if (cap < 4) return 0; out[0] = 'n'; out[1] = 'a'; out[2] = 'n'; out[3] = 0; return 3; }
    if (signbit(v)) { buf[k++] = '-'; v = -v; }   /* keeps -0 */
    if (v == 0.0) { buf[k++] = '0'; goto done; }
    if (isinf(v)) { buf[k++] = 'i'; buf[k++] = 'n'; buf[k++] = 'f'; goto done; }
    a = v;
    e = (int)floor(log10(a));
    scaled = a / pow(10.0, (double)(e - (nd - 1)));
    mant = (unsigned long long)(scaled + 0.5);
    if (mant >= 1000000000ull) { mant /= 10u; e++; }
    if (mant < 100000000ull) { mant *= 10u; e--; }
    for (i = 0; i < 9; i++) { dig[8 - i] = (char)('0' + (int)(mant % 10u)); mant /= 10u; }
    last = 8;
    while (last > 0 && dig[last] == '0') last--;
    if (e >= -4 && e < 9) {
        point = e + 1;            /* digits before the decimal point */
        if (point <= 0) {
            buf[k++] = '0'; buf[k++] = '.';
            for (i = 0; i < (size_t)(-point); i++) buf[k++] = '0';
            for (i = 0; i <= (size_t)last; i++) buf[k++] = dig[i];
        } else {
            for (i = 0; i < (size_t)point; i++) buf[k++] = (i <= (size_t)last || i < 9) ? dig[i] : '0';
            if (last >= point) {
                buf[k++] = '.';
                for (i = (size_t)point; i <= (size_t)last; i++) buf[k++] = dig[i];
            }
        }
    } else {
        buf[k++] = dig[0];
        if (last > 0) { buf[k++] = '.'; for (i = 1; i <= (size_t)last; i++) buf[k++] = dig[i]; }
        buf[k++] = 'e';
        if (e < 0) { buf[k++] = '-'; e = -e; } else buf[k++] = '+';
        if (e >= 100) buf[k++] = (char)('0' + e / 100);
        buf[k++] = (char)('0' + (e / 10) % 10);
        buf[k++] = (char)('0' + e % 10);
    }
done:
    if (k + 1 > cap) return 0;
    for (i = 0; i < k; i++) out[i] = buf[i];
    out[k] = '\0';
    return k;
}

static const double pow10_exact[23] = {
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22
};

int dhpsf_parse_double(const char *s, double *out)
{
    unsigned long long mant = 0;
    int neg = 0, digits = 0, sig = 0, e10 = 0, eneg = 0, ev = 0, edigits = 0;
    double v;
    if (*s == '+' || *s == '-') neg = (*s++ == '-');
    for (; *s >= '0' && *s <= '9'; s++, digits++) {
        if (sig < 19) { mant = mant * 10u + (unsigned)(*s - '0'); if (mant) sig++; }
        else e10++;                      /* digits past the 19th only scale */
    }
    if (*s == '.') {
        for (s++; *s >= '0' && *s <= '9'; s++, digits++) {
            if (sig < 19) { mant = mant * 10u + (unsigned)(*s - '0'); if (mant) sig++; e10--; }
        }
    }
    if (!digits) return -1;
    if (*s == 'e' || *s == 'E') {
        s++;
        if (*s == '+' || *s == '-') eneg = (*s++ == '-');
        for (; *s >= '0' && *s <= '9'; s++, edigits++)
            if (ev < 100000) ev = ev * 10 + (*s - '0');
        if (!edigits) return -1;
        e10 += eneg ? -ev : ev;
    }
    if (*s) return -1;
    v = (double)mant;
    if (mant == 0 || e10 == 0) {
        /* exact */
    } else if (mant <= (1ull << 53) && e10 > 0 && e10 <= 22) {
        v *= pow10_exact[e10];           /* one rounding: correctly rounded */
    } else if (mant <= (1ull << 53) && e10 < 0 && e10 >= -22) {
        v /= pow10_exact[-e10];
    } else if (e10 > 0) {
        for (; e10 > 22 && v < 1e308; e10 -= 22) v *= 1e22;
        v = (v < 1e308) ? v * pow10_exact[e10 > 22 ? 22 : e10] : HUGE_VAL;
    } else {
        for (; e10 < -22 && v > 0.0; e10 += 22) v /= 1e22;
        v /= pow10_exact[-e10 > 22 ? 22 : -e10];
    }
    *out = neg ? -v : v;
    return 0;
}

int dhpsf_parse_long(const char *s, long *out)
{
    long v = 0;
    int neg = 0, n = 0;
    if (*s == '+' || *s == '-') neg = (*s++ == '-');
    for (; *s >= '0' && *s <= '9'; s++) {
        if (++n > 18) return -1;
        v = v * 10 + (*s - '0');
    }
    if (!n || *s) return -1;
    *out = neg ? -v : v;
    return 0;
}
