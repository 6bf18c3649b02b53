/* The core may not use stdio (firmware links without it), so the
 * calibration writer formats numbers itself. 9 significant digits are what
 * a float needs to read back bit-identically through strtod. */
#include <math.h>
#include "fmt.h"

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
