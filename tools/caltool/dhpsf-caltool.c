/* dhpsf-caltool: the calibration's three forms, for firmware.
 *
 *   dhpsf-caltool convert IN OUT [--to FORM] [--name NAME]
 *   dhpsf-caltool info FILE
 *   dhpsf-caltool --check FILE...
 *
 * IN is a text calibration (docs/calibration.md) or a blob
 * (docs/calibration-blob.md), told apart by the blob's magic. FORM is text,
 * blob, header (const float arrays + a const dhpsf_calib, nothing to parse at
 * run time) or blob-header (the blob as a const uint8_t array + a loader);
 * without --to it follows OUT's extension (.txt/.cal, .bin/.dhpc, .h).
 * Every form goes through the library's own parser, writer and validation,
 * so what this tool accepts is exactly what the firmware accepts. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/calib_blob.h"
#include "dhpsf/dhpsf.h"
#include "outfile.h"
#include "toolutil.h"

#define PROG "dhpsf-caltool"
#define MAX_INPUT (8u << 20)
#define NAME_MAX_LEN 64

enum form { FORM_NONE, FORM_TEXT, FORM_BLOB, FORM_HEADER, FORM_BLOB_HEADER };

static const char *form_name(enum form f)
{
    switch (f) {
    case FORM_TEXT: return "text";
    case FORM_BLOB: return "blob";
    case FORM_HEADER: return "header";
    case FORM_BLOB_HEADER: return "blob-header";
    default: return "?";
    }
}

#define fail(...) tool_report(PROG, __VA_ARGS__)

static void usage(FILE *f)
{
    fputs("usage: dhpsf-caltool convert IN OUT [--to FORM] [--name NAME]\n"
          "       dhpsf-caltool info FILE\n"
          "       dhpsf-caltool --check FILE...\n"
          "  IN, FILE  a text calibration or a blob (detected by its \"DHPC\" magic)\n"
          "  OUT       file to write, '-' for stdout (then --to is required)\n"
          "  --to FORM text | blob | header | blob-header; default from OUT's extension:\n"
          "            .txt .cal -> text, .bin .dhpc -> blob, .h -> header\n"
          "  --name N  C identifier of the calibration in a header (default: OUT's\n"
          "            base name, e.g. cam0.h -> cam0)\n"
          "  info      summary of the table; --check: validate only (exit 0 = valid)\n",
          f);
}

/* ------------------------------------------------------------- input */

typedef struct {
    enum form form;
    size_t bytes;        /* file size */
    size_t padding;      /* blob only: bytes after its end, ignored */
    uint32_t crc;        /* blob only */
    dhpsf_calib_buf *buf;
} input;

/* Reads and fully validates a text or blob calibration. 0 or -1 (reported). */
static int load(const char *path, input *in)
{
    char err[1024], *data;
    size_t len;
    dhpsf_err e;
    memset(in, 0, sizeof *in);
    if (tool_read_file(path, MAX_INPUT, &data, &len, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    in->buf = malloc(sizeof *in->buf);
    if (in->buf == NULL) {
        fail("out of memory");
        free(data);
        return -1;
    }
    in->bytes = len;
    if (len >= 4 && memcmp(data, "DHPC", 4) == 0) {
        size_t want;
        in->form = FORM_BLOB;
        e = dhpsf_calib_blob_load(data, len, in->buf);
        if (e != DHPSF_OK) {
            fail("%s: not a valid calibration blob: %s", path,
                 e == DHPSF_CALIB_BLOB_ERR_CRC ? "CRC mismatch (corrupted)" : dhpsf_strerror(e));
            goto bad;
        }
        /* bytes after the blob's end (erased flash, sector padding) are
         * ignored, as by the library: what it loads, this tool accepts */
        want = dhpsf_calib_blob_size(&in->buf->cal);
        if (want < 4 || want > len) want = len; /* cannot be: the loader checked total_bytes */
        in->padding = len - want;
        in->crc = dhpsf_calib_blob_crc32(data, want - 4);
    } else {
        int line = 0;
        in->form = FORM_TEXT;
        if (len >= 2 && data[0] == '/' && (data[1] == '*' || data[1] == '/')) {
            fail("%s: looks like a C header; convert from the text or blob it was made from", path);
            goto bad;
        }
        e = dhpsf_calib_parse(data, len, in->buf, &line);
        if (e != DHPSF_OK) {
            if (line > 0)
                fail("%s:%d: %s", path, line, dhpsf_strerror(e));
            else
                fail("%s: %s", path, dhpsf_strerror(e));
            goto bad;
        }
    }
    free(data);
    return 0;
bad:
    free(data);
    free(in->buf);
    in->buf = NULL;
    return -1;
}

/* ------------------------------------------------------------ output */

/* Every output goes through outfile.h: complete or absent, and a device or
 * a symlink is never removed. */
typedef outfile sink;

static int out_open(sink *s, const char *path)
{
    char err[512];
    if (outfile_open(s, path, 0, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    return 0;
}

static int out_close(sink *s)
{
    char err[512];
    if (outfile_commit(s, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    return 0;
}

static int write_bytes(const char *path, const void *data, size_t len)
{
    char err[512];
    if (outfile_write_all(path, data, len, 0, err, sizeof err) != 0) {
        fail("%s", err);
        return -1;
    }
    return 0;
}

/* Text inside a C comment: a star then a slash would end it and a slash
 * then a star draws a warning, so a space goes between the two; control
 * characters become '?'. (A path holds any byte but NUL.) */
static void put_comment_text(FILE *f, const char *s)
{
    const char *c;
    for (c = s; *c; c++) {
        fputc((unsigned char)*c < 0x20 || *c == 0x7f ? '?' : *c, f);
        if ((c[0] == '*' && c[1] == '/') || (c[0] == '/' && c[1] == '*'))
            fputc(' ', f);
    }
}

static int emit_text(const dhpsf_calib *cal, const char *out)
{
    int need = dhpsf_calib_format(cal, NULL, 0), rc;
    char *text;
    if (need < 0) {
        fail("cannot format the calibration: %s", dhpsf_strerror(need));
        return -1;
    }
    text = malloc((size_t)need + 1);
    if (text == NULL) {
        fail("out of memory");
        return -1;
    }
    rc = dhpsf_calib_format(cal, text, (size_t)need + 1);
    if (rc != need) {
        fail("cannot format the calibration: %s", dhpsf_strerror(rc < 0 ? rc : DHPSF_ERR_SIZE));
        free(text);
        return -1;
    }
    rc = write_bytes(out, text, (size_t)need);
    free(text);
    return rc;
}

/* The blob bytes of cal in a malloc'd buffer. */
static unsigned char *make_blob(const dhpsf_calib *cal, size_t *len)
{
    size_t size = dhpsf_calib_blob_size(cal);
    unsigned char *b;
    dhpsf_err e;
    if (size == 0) {
        fail("the calibration cannot be stored as a blob: %s",
             dhpsf_calib_validate(cal) ? dhpsf_strerror(dhpsf_calib_validate(cal))
                                       : "depth table differs from the green table");
        return NULL;
    }
    b = malloc(size);
    if (b == NULL) {
        fail("out of memory");
        return NULL;
    }
    e = dhpsf_calib_blob_write(cal, b, size, len);
    if (e != DHPSF_OK) {
        fail("blob writer failed: %s", dhpsf_strerror(e));
        free(b);
        return NULL;
    }
    return b;
}

static int emit_blob(const dhpsf_calib *cal, const char *out)
{
    size_t len;
    unsigned char *b = make_blob(cal, &len);
    int rc;
    if (b == NULL) return -1;
    rc = write_bytes(out, b, len);
    free(b);
    return rc;
}

/* Hex float literal: the exact bits, whatever the compiler's decimal rounding. */
static void put_float(FILE *f, float v)
{
    fprintf(f, "%af", (double)v);
}

static void put_array(FILE *f, const char *name, const char *suffix, const char *what, const float *v, int n)
{
    int i;
    fprintf(f, "/* %s */\nstatic const float %s_%s[%d] = {\n", what, name, suffix, n);
    for (i = 0; i < n; i++) {
        fputs("    ", f);
        put_float(f, v[i]);
        fprintf(f, ",%*s/* %.9g */\n", 1, "", (double)v[i]);
    }
    fputs("};\n\n", f);
}

static void put_guard(FILE *f, const char *name, const char *tail)
{
    const char *c;
    for (c = name; *c; c++) fputc(toupper((unsigned char)*c), f);
    fputs(tail, f);
}

static void put_field(FILE *f, const char *field, float v)
{
    fprintf(f, "    .%s = ", field);
    put_float(f, v);
    fprintf(f, ", /* %.9g */\n", (double)v);
}

static int emit_header(const dhpsf_calib *cal, const char *src, const char *name, const char *out)
{
    sink s;
    FILE *f;
    int three = cal->channels == 3;
    if (out_open(&s, out) != 0) return -1;
    f = s.f;
    fputs("/* Generated by " PROG " from ", f);
    put_comment_text(f, src);
    fputs(": do not edit, regenerate.\n", f);
    fprintf(f, " * dhpsf calibration: %d samples, z %.9g .. %.9g mm, %s.\n", cal->n, (double)cal->z_mm[0],
            (double)cal->z_mm[cal->n - 1], three ? "per-colour tables (R, G, B; depth = G)" : "one table");
    fputs(" *\n"
          " * Firmware use (no file system, no parser, nothing copied: the tables are\n"
          " * const and stay in flash):\n"
          " *     #include \"dhpsf/dhpsf.h\"\n", f);
    fprintf(f, " *     #include \"%s.h\"\n", name);
    fprintf(f, " *     dhpsf_init(ws, size, &cfg, &%s, &ctx);  (validates the table)\n", name);
    fputs(" * Values are hexadecimal float literals, bit-exact; the comment is the\n"
          " * decimal value. */\n", f);
    fputs("#ifndef ", f);
    put_guard(f, name, "_H\n#define ");
    put_guard(f, name, "_H\n\n#include \"dhpsf/dhpsf.h\"\n\n");
    put_array(f, name, "z_mm", "object distance, mm, increasing", cal->z_mm, cal->n);
    if (three) {
        static const char *cn[3] = {"r", "g", "b"};
        static const char *cw[3] = {"red", "green (also the depth table)", "blue"};
        int c;
        char what[96];
        for (c = 0; c < 3; c++) {
            char suffix[16];
            snprintf(what, sizeof what, "theta, deg (unwrapped), %s", cw[c]);
            snprintf(suffix, sizeof suffix, "theta_%s", cn[c]);
            put_array(f, name, suffix, what, cal->theta_ch[c], cal->n);
            snprintf(what, sizeof what, "p (half lobe separation), px, %s", cw[c]);
            snprintf(suffix, sizeof suffix, "p_%s", cn[c]);
            put_array(f, name, suffix, what, cal->p_ch[c], cal->n);
        }
    } else {
        put_array(f, name, "theta_deg", "theta, deg (unwrapped)", cal->theta_deg, cal->n);
        put_array(f, name, "p_px", "p (half lobe separation), px", cal->p_px, cal->n);
    }
    fprintf(f, "static const dhpsf_calib %s = {\n", name);
    fprintf(f, "    .n = %d,\n", cal->n);
    fprintf(f, "    .z_mm = %s_z_mm,\n", name);
    if (three) {
        fprintf(f, "    .theta_deg = %s_theta_g,\n    .p_px = %s_p_g,\n", name, name);
    } else {
        fprintf(f, "    .theta_deg = %s_theta_deg,\n    .p_px = %s_p_px,\n", name, name);
    }
    put_field(f, "sigma_px", cal->sigma_px);
    put_field(f, "theta_min_deg", cal->theta_min_deg);
    put_field(f, "theta_max_deg", cal->theta_max_deg);
    put_field(f, "p_min_px", cal->p_min_px);
    put_field(f, "p_max_px", cal->p_max_px);
    fprintf(f, "    .tile = %d,\n    .q = %d,\n", cal->tile, cal->q);
    put_field(f, "annulus_lo_px", cal->annulus_lo_px);
    put_field(f, "annulus_hi_px", cal->annulus_hi_px);
    put_field(f, "smooth_px", cal->smooth_px);
    put_field(f, "wiener_snr", cal->wiener_snr);
    put_field(f, "conf_min", cal->conf_min);
    fprintf(f, "    .channels = %d,\n", three ? 3 : 1);
    if (three) {
        fprintf(f, "    .theta_ch = {%s_theta_r, %s_theta_g, %s_theta_b},\n", name, name, name);
        fprintf(f, "    .p_ch = {%s_p_r, %s_p_g, %s_p_b},\n", name, name, name);
    }
    fputs("};\n\n#endif\n", f);
    return out_close(&s);
}

static int emit_blob_header(const dhpsf_calib *cal, const char *src, const char *name, const char *out)
{
    sink s;
    FILE *f;
    size_t len, i;
    unsigned char *b = make_blob(cal, &len);
    if (b == NULL) return -1;
    if (out_open(&s, out) != 0) {
        free(b);
        return -1;
    }
    f = s.f;
    fputs("/* Generated by " PROG " from ", f);
    put_comment_text(f, src);
    fputs(": do not edit, regenerate.\n", f);
    fprintf(f, " * dhpsf calibration blob (docs/calibration-blob.md): %zu bytes, version %d,\n", len,
            DHPSF_CALIB_BLOB_VERSION);
    fprintf(f, " * %d samples, %s, CRC-32 0x%08lx.\n", cal->n, cal->channels == 3 ? "3 channels" : "one table",
            (unsigned long)dhpsf_calib_blob_crc32(b, len - 4));
    fputs(" *\n"
          " * Firmware use: the blob stays in flash; the loader checks the CRC and every\n"
          " * invariant, then copies the tables into a RAM buffer:\n"
          " *     static dhpsf_calib_buf buf;\n", f);
    fprintf(f, " *     if (%s_load(&buf) != DHPSF_OK) ...;   then use &buf.cal\n", name);
    fputs(" * (a flash partition holding the same bytes can instead be used in place\n"
          " * with dhpsf_calib_blob_view). */\n", f);
    fputs("#ifndef ", f);
    put_guard(f, name, "_H\n#define ");
    put_guard(f, name, "_H\n\n#include <stdint.h>\n#include \"dhpsf/calib_blob.h\"\n\n");
    fputs("#if defined(__GNUC__) || defined(__clang__)\n", f);
    fprintf(f, "#define %s_ALIGNED __attribute__((aligned(4)))\n#else\n#define %s_ALIGNED\n#endif\n\n", name, name);
    fprintf(f, "static const uint8_t %s_blob[%zu] %s_ALIGNED = {", name, len, name);
    for (i = 0; i < len; i++) fprintf(f, "%s0x%02x,", i % 12 ? " " : "\n    ", b[i]);
    fputs("\n};\n\n", f);
    fprintf(f, "/* Validates %s_blob and copies it into *buf; then use &buf->cal. */\n", name);
    fprintf(f, "static inline dhpsf_err %s_load(dhpsf_calib_buf *buf)\n{\n", name);
    fprintf(f, "    return dhpsf_calib_blob_load(%s_blob, sizeof %s_blob, buf);\n}\n\n#endif\n", name, name);
    free(b);
    return out_close(&s);
}

/* -------------------------------------------------------------- info */

static void info(const char *path, const input *in)
{
    const dhpsf_calib *c = &in->buf->cal;
    static const char *cn[3] = {"R", "G", "B"};
    int n = c->n, k;
    printf("file       %s\n", path);
    if (in->form == FORM_BLOB) {
        printf("form       blob version %d, %zu bytes, CRC-32 0x%08lx (verified)\n", DHPSF_CALIB_BLOB_VERSION,
               in->bytes - in->padding, (unsigned long)in->crc);
        if (in->padding)
            printf("           the file has %zu bytes of padding after it (ignored)\n", in->padding);
    } else {
        printf("form       text version %d, %zu bytes (blob: %zu bytes)\n", DHPSF_CAL_VERSION, in->bytes,
               dhpsf_calib_blob_size(c));
    }
    printf("samples    %d, z %.6g .. %.6g mm\n", n, (double)c->z_mm[0], (double)c->z_mm[n - 1]);
    printf("channels   %s\n", c->channels == 3 ? "3 (R, G, B tables; depth from G)" : "1 (one table for every plane)");
    printf("theta      %.4g .. %.4g deg unwrapped (%+.2f deg over the table), valid %.6g .. %.6g deg\n",
           (double)c->theta_deg[0], (double)c->theta_deg[n - 1], (double)(c->theta_deg[n - 1] - c->theta_deg[0]),
           (double)c->theta_min_deg, (double)c->theta_max_deg);
    printf("p          %.4g .. %.4g px\n", (double)c->p_min_px, (double)c->p_max_px);
    printf("sigma      %.4g px\n", (double)c->sigma_px);
    if (c->channels == 3)
        for (k = 0; k < 3; k++)
            printf("%s          theta %.4g .. %.4g deg, p %.4g .. %.4g px\n", cn[k], (double)c->theta_ch[k][0],
                   (double)c->theta_ch[k][n - 1], (double)c->p_ch[k][0], (double)c->p_ch[k][n - 1]);
    printf("suggest    tile %d, q %d, annulus %.4g .. %.4g px, smooth %.4g px, wiener_snr %.4g, conf_min %.4g"
           " (0 = library default)\n",
           c->tile, c->q, (double)c->annulus_lo_px, (double)c->annulus_hi_px, (double)c->smooth_px,
           (double)c->wiener_snr, (double)c->conf_min);
}

/* -------------------------------------------------------------- main */


static enum form form_of_name(const char *s)
{
    if (strcmp(s, "text") == 0) return FORM_TEXT;
    if (strcmp(s, "blob") == 0) return FORM_BLOB;
    if (strcmp(s, "header") == 0) return FORM_HEADER;
    if (strcmp(s, "blob-header") == 0) return FORM_BLOB_HEADER;
    return FORM_NONE;
}

static enum form form_of_path(const char *p)
{
    if (tool_ends_with(p, ".txt") || tool_ends_with(p, ".cal")) return FORM_TEXT;
    if (tool_ends_with(p, ".bin") || tool_ends_with(p, ".dhpc")) return FORM_BLOB;
    if (tool_ends_with(p, ".h")) return FORM_HEADER;
    return FORM_NONE;
}

static int valid_ident(const char *s)
{
    const char *c;
    if (!(isalpha((unsigned char)*s) || *s == '_') || strlen(s) > NAME_MAX_LEN) return 0;
    for (c = s; *c; c++)
        if (!(isalnum((unsigned char)*c) || *c == '_')) return 0;
    return 1;
}

/* Why the generated header would not compile with NAME (and the names
 * derived from it: NAME_z_mm, NAME_blob, NAME_load, the guard NAME_H), or
 * would break the program that includes it, or NULL when it is safe. The
 * rule (docs/calibration-blob.md): a C identifier that does not begin with
 * '_' (reserved at file scope), is no C keyword, no name of <stddef.h> or
 * <stdint.h>, no standard-library name a program is likely to use (main,
 * printf, exit, errno, ...) and not in the library's dhpsf namespace. */
static const char *ident_clash(const char *s)
{
    /* the C library's names a program most likely has in scope beside the
     * header: <stdio.h>, <stdlib.h>, <string.h>, <math.h>, <errno.h>,
     * <assert.h>, <stdbool.h>, <complex.h>, <time.h>, <signal.h> */
    static const char *const libc[] = {
        "main", "abort", "abs", "assert", "atexit", "atof", "atoi", "atol", "bsearch", "calloc", "div", "errno",
        "exit", "free", "getenv", "labs", "malloc", "qsort", "rand", "realloc", "srand", "strtod", "strtol",
        "system", "EXIT_SUCCESS", "EXIT_FAILURE", "RAND_MAX", "FILE", "EOF", "BUFSIZ", "stdin", "stdout",
        "stderr", "printf", "fprintf", "sprintf", "snprintf", "scanf", "sscanf", "puts", "fputs", "fgets",
        "putchar", "getchar", "fopen", "fclose", "fread", "fwrite", "fflush", "fseek", "ftell", "remove",
        "rename", "perror", "memcpy", "memmove", "memset", "memcmp", "memchr", "strlen", "strcpy", "strncpy",
        "strcat", "strcmp", "strncmp", "strchr", "strrchr", "strstr", "strtok", "strerror", "sin", "cos", "tan",
        "asin", "acos", "atan", "atan2", "exp", "log", "log10", "log2", "pow", "sqrt", "floor", "ceil", "round",
        "fabs", "fmod", "fmin", "fmax", "hypot", "HUGE_VAL", "INFINITY", "NAN", "complex", "imaginary", "I",
        "time", "clock", "signal", "raise", "setjmp", "longjmp", "va_list", "va_start", "va_arg", "va_end"};
    /* C89 to C23, and what <stddef.h> and <stdint.h> (included by the
     * header) declare besides the *int*_t family checked below */
    static const char *const taken[] = {
        "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
        "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
        "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
        "volatile", "while", "alignas", "alignof", "bool", "constexpr", "false", "nullptr",
        "static_assert", "thread_local", "true", "typeof", "typeof_unqual", "asm", "NULL", "offsetof",
        "size_t", "ptrdiff_t", "wchar_t", "max_align_t", "intptr_t", "uintptr_t", "intmax_t", "uintmax_t"};
    size_t i, n = strlen(s);
    char low[NAME_MAX_LEN + 1];
    for (i = 0; i < sizeof taken / sizeof *taken; i++)
        if (strcmp(s, taken[i]) == 0) return "is a C keyword or a name the header's includes define";
    for (i = 0; i < sizeof libc / sizeof *libc; i++)
        if (strcmp(s, libc[i]) == 0) return "is a C standard library name (the program's own main, printf, ...)";
    if (s[0] == '_') return "begins with '_' (reserved at file scope: _abc, _Bool, __x)";
    /* int8_t, uint_least16_t, INT8_MAX, UINT64_C, SIZE_MAX, ...: a leading
     * "int"/"uint" and a trailing "_t", or a capitalised standard macro */
    if ((strncmp(s, "int", 3) == 0 || strncmp(s, "uint", 4) == 0) && n > 2 && strcmp(s + n - 2, "_t") == 0)
        return "is a <stdint.h> type";
    if ((strncmp(s, "INT", 3) == 0 || strncmp(s, "UINT", 4) == 0 || strncmp(s, "SIZE_", 5) == 0 ||
         strncmp(s, "PTRDIFF_", 8) == 0 || strncmp(s, "WCHAR_", 6) == 0 || strncmp(s, "WINT_", 5) == 0 ||
         strncmp(s, "SIG_ATOMIC_", 11) == 0) &&
        (tool_ends_with(s, "_MAX") || tool_ends_with(s, "_MIN") || tool_ends_with(s, "_C") || tool_ends_with(s, "_WIDTH")))
        return "is a <stdint.h> macro";
    /* the library's own names (dhpsf_calib, dhpsf_calib_blob_load, the guard
     * DHPSF_DHPSF_H, ...); "dhpsf_cal", the default, is not one of them */
    for (i = 0; i < n && i < NAME_MAX_LEN; i++) low[i] = (char)tolower((unsigned char)s[i]);
    low[i] = '\0';
    if (strncmp(low, "dhpsf", 5) == 0 && strcmp(s, "dhpsf_cal") != 0) return "uses the library's prefix (dhpsf, DHPSF)";
    return NULL;
}

/* OUT's base name without extension, as a C identifier: other characters
 * become '_', leading '_'s are dropped; a name that then does not start
 * with a letter (1x.h, _abc.h) or clashes (int.h, main.h, dhpsf.h) gets the
 * prefix cal_ (cal_1x, cal_abc, cal_main), never a leading '_'; nothing
 * left gives dhpsf_cal. At most NAME_MAX_LEN characters. */
static void default_name(const char *out, char *name, size_t cap)
{
    const char *b = strrchr(out, '/');
    char base[NAME_MAX_LEN + 1];
    size_t k = 0;
    int dropped = 0, prefix;
    b = b ? b + 1 : out;
    for (; *b && *b != '.' && k < NAME_MAX_LEN; b++) {
        char c = isalnum((unsigned char)*b) ? *b : '_';
        if (c == '_' && k == 0) {
            dropped = 1;
            continue;
        }
        base[k++] = c;
    }
    base[k] = '\0';
    if (k == 0) {
        snprintf(name, cap, "dhpsf_cal");
        return;
    }
    prefix = dropped || !isalpha((unsigned char)base[0]) || ident_clash(base) != NULL;
    snprintf(name, cap, "%s%.*s", prefix ? "cal_" : "", prefix ? NAME_MAX_LEN - 4 : NAME_MAX_LEN, base);
}

static int cmd_convert(int argc, char **argv)
{
    const char *in_path = NULL, *out = NULL, *name_arg = NULL;
    enum form to = FORM_NONE;
    char name[NAME_MAX_LEN + 2];
    input in;
    int i, rc;
    for (i = 2; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--to") == 0 || strcmp(a, "--name") == 0) {
            if (i + 1 >= argc) {
                fail("%s needs a value", a);
                return 2;
            }
            if (strcmp(a, "--to") == 0) {
                to = form_of_name(argv[++i]);
                if (to == FORM_NONE) {
                    fail("--to: unknown form '%s' (text, blob, header, blob-header)", argv[i]);
                    return 2;
                }
            } else {
                name_arg = argv[++i];
                if (!valid_ident(name_arg)) {
                    fail("--name: '%s' is not a C identifier (a letter, then letters, digits, _; at most %d)",
                         name_arg, NAME_MAX_LEN);
                    return 2;
                }
                if (ident_clash(name_arg) != NULL) {
                    fail("--name: '%s' %s; the header would not compile or would clash (choose another)",
                         name_arg, ident_clash(name_arg));
                    return 2;
                }
            }
        } else if (a[0] == '-' && a[1] != '\0') {
            fail("unknown option '%s' (see --help)", a);
            return 2;
        } else if (in_path == NULL) {
            in_path = a;
        } else if (out == NULL) {
            out = a;
        } else {
            fail("convert takes IN and OUT, got also '%s'", a);
            return 2;
        }
    }
    if (in_path == NULL || out == NULL) {
        fail("convert needs IN and OUT (see --help)");
        return 2;
    }
    if (to == FORM_NONE) to = form_of_path(out);
    if (to == FORM_NONE) {
        fail("%s: cannot tell the form from the name; add --to text|blob|header|blob-header", out);
        return 2;
    }
    if (name_arg)
        snprintf(name, sizeof name, "%s", name_arg);
    else
        default_name(strcmp(out, "-") == 0 ? "dhpsf_cal" : out, name, sizeof name);
    if (load(in_path, &in) != 0) return 1;
    switch (to) {
    case FORM_TEXT: rc = emit_text(&in.buf->cal, out); break;
    case FORM_BLOB: rc = emit_blob(&in.buf->cal, out); break;
    case FORM_HEADER: rc = emit_header(&in.buf->cal, in_path, name, out); break;
    default: rc = emit_blob_header(&in.buf->cal, in_path, name, out); break;
    }
    free(in.buf);
    return rc == 0 ? 0 : 1;
}

int main(int argc, char **argv)
{
    input in;
    int i, rc = 0;
    if (argc < 2) {
        fail("missing command: convert, info or --check (see --help)");
        return 2;
    }
    if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        usage(stdout);
        return 0;
    }
    if (strcmp(argv[1], "convert") == 0) return cmd_convert(argc, argv);
    if (strcmp(argv[1], "info") == 0) {
        if (argc != 3) {
            fail("info takes one FILE");
            return 2;
        }
        if (load(argv[2], &in) != 0) return 1;
        info(argv[2], &in);
        free(in.buf);
        return 0;
    }
    if (strcmp(argv[1], "--check") == 0 || strcmp(argv[1], "check") == 0) {
        if (argc < 3) {
            fail("--check needs at least one FILE");
            return 2;
        }
        for (i = 2; i < argc; i++) {
            if (load(argv[i], &in) != 0) {
                rc = 1;
                continue;
            }
            printf("%s: ok (%s, %d samples, %d channel%s", argv[i], form_name(in.form), in.buf->cal.n,
                   in.buf->cal.channels == 3 ? 3 : 1, in.buf->cal.channels == 3 ? "s" : "");
            if (in.padding) printf("; %zu bytes after the blob's end, ignored", in.padding);
            printf(")\n");
            free(in.buf);
        }
        return rc;
    }
    fail("unknown command '%s' (convert, info, --check; see --help)", argv[1]);
    return 2;
}
