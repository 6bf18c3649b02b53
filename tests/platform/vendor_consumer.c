/* A program of a vendor's, built against an installed dhpsf through
 * pkg-config (tests/platform/test_vendor.sh): it runs in the user's locale
 * (LC_ALL=de_DE.UTF-8 there, a comma as decimal point) and must still read
 * a calibration table and write it back with decimal points. */
#include <locale.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dhpsf/dhpsf.h>

int main(int argc, char **argv)
{
    static dhpsf_calib_buf buf;
    static char text[1 << 16], out[1 << 16];
    size_t len;
    int line = 0, n;
    FILE *f;
    dhpsf_err e;
    if (argc != 2) { fprintf(stderr, "usage: vendor_consumer CAL.txt\n"); return 2; }
#ifndef DHPSF_ARITH_BUILD
#error "dhpsf.pc's Cflags define DHPSF_ARITH_BUILD"
#endif
    /* the arithmetic compiled against is the one linked with */
    if (dhpsf_arith() != DHPSF_ARITH_BUILD) { fprintf(stderr, "vendor_consumer: built for another arithmetic\n"); return 1; }
    if (!setlocale(LC_ALL, "")) { fprintf(stderr, "vendor_consumer: the locale in the environment is not installed\n"); return 2; }
    f = fopen(argv[1], "rb");
    if (!f) { perror(argv[1]); return 2; }
    len = fread(text, 1, sizeof text, f);
    fclose(f);
    e = dhpsf_calib_parse(text, len, &buf, &line);
    if (e) { fprintf(stderr, "vendor_consumer: %s:%d: %s\n", argv[1], line, dhpsf_strerror(e)); return 1; }
    n = dhpsf_calib_format(&buf.cal, out, sizeof out);
    if (n < 0) { fprintf(stderr, "vendor_consumer: format: %s\n", dhpsf_strerror(n)); return 1; }
    /* printf follows the locale (a comma here); the library does not */
    printf("dhpsf %d.%d.%d (%s), LC_NUMERIC %s: %d samples, z %g .. %g mm, sigma %g px\n", DHPSF_VERSION_MAJOR,
           DHPSF_VERSION_MINOR, DHPSF_VERSION_PATCH, dhpsf_arithmetic(), setlocale(LC_NUMERIC, NULL), buf.cal.n,
           (double)buf.cal.z_mm[0], (double)buf.cal.z_mm[buf.cal.n - 1], (double)buf.cal.sigma_px);
    {
        const char *s = strstr(out, "sigma_px ");
        const char *end = s ? strchr(s, '\n') : NULL;
        if (!s || !end) { fprintf(stderr, "vendor_consumer: no sigma_px line written\n"); return 1; }
        printf("written back: %.*s\n", (int)(end - s), s);
    }
    return 0;
}
