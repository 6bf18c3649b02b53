/* The core never allocates, prints, exits or keeps mutable global state
 * (dhpsf.h; docs/api.md, "Rules the library keeps"):
 *  (a) nm on every core and KissFFT object: no reference to an allocator,
 *      stdio, exit/abort/assert; objdump: no symbol in a writable data
 *      section (.data, .bss, common, thread-local; .data.rel.ro is fine:
 *      a const table of pointers, read-only after relocation);
 *      nor to thread creation or locking (the core creates no thread:
 *      parallelism comes from the caller's runner);
 *  (b) the whole API runs with tests/noalloc.so preloaded and armed (any
 *      malloc/calloc/realloc/free aborts), also through the pthread runner
 *      (dhpsf/threads.h, created before arming: running batches allocates
 *      nothing either). If this process was not started with the preload,
 *      it re-executes itself with LD_PRELOAD set.
 * Environment: B (build dir, default build). */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cmocka.h>

#include "dhpsf/threads.h"
#include "testutil.h"

static const char *build_dir(void)
{
    const char *b = getenv("B");
    return b && *b ? b : "build";
}

/* ------------------------------------------------------------- (a) nm */

static const char *const forbidden[] = {
    "malloc", "calloc", "realloc", "free", "posix_memalign", "aligned_alloc", "memalign", "valloc", "strdup",
    "strndup", "printf", "fprintf", "sprintf", "snprintf", "vprintf", "vfprintf", "vsnprintf", "puts", "fputs",
    "putchar", "fputc", "fwrite", "perror", "fopen", "fclose", "fread", "exit", "_exit", "_Exit", "abort",
    "atexit", "__assert_fail", "qsort", "getenv", "setlocale", "time", "clock", "rand", "srand",
    "stdout", "stderr", "stdin", "__printf_chk", "__fprintf_chk", "__sprintf_chk", "__snprintf_chk",
    "__vfprintf_chk", "longjmp", "signal", "raise", "pthread_create", "pthread_join", "pthread_mutex_lock",
    "pthread_cond_wait", "thrd_create", "mtx_lock", "fork", "clone", "sem_wait", NULL};

static int is_forbidden(const char *sym)
{
    int i;
    char base[256];
    const char *at = strchr(sym, '@'); /* malloc@GLIBC_2.2.5 */
    size_t n = at ? (size_t)(at - sym) : strlen(sym);
    if (n >= sizeof base) return 0;
    memcpy(base, sym, n);
    base[n] = '\0';
    for (i = 0; forbidden[i]; i++)
        if (strcmp(base, forbidden[i]) == 0) return 1;
    return 0;
}

/* Runs nm -P -A over the objects; calls fn(file, sym, type) per line.
 * Returns the number of objects seen. */
static int nm_scan(void (*fn)(const char *file, const char *sym, char type, int *bad), int *bad)
{
    char cmd[1024], line[1024], last[512] = "";
    FILE *p;
    int objects = 0;
    snprintf(cmd, sizeof cmd, "nm -P -A %s/core/*.o %s/kiss/*.o 2>&1", build_dir(), build_dir());
    p = popen(cmd, "r");
    if (!p) fail_msg("cannot run nm: %s", strerror(errno));
    while (fgets(line, sizeof line, p)) {
        char file[512], sym[512], type;
        if (sscanf(line, "%511[^:]: %511s %c", file, sym, &type) != 3) {
            print_message("nm: unexpected line: %s", line);
            (*bad)++;
            continue;
        }
        if (strcmp(file, last) != 0) {
            objects++;
            snprintf(last, sizeof last, "%s", file);
        }
        fn(file, sym, type, bad);
    }
    if (pclose(p) != 0) {
        print_message("nm failed (is binutils installed, is %s/core built?)\n", build_dir());
        (*bad)++;
    }
    return objects;
}

static void check_undefined(const char *file, const char *sym, char type, int *bad)
{
    if (type == 'U' && is_forbidden(sym)) {
        print_message("%s references %s\n", file, sym);
        (*bad)++;
    }
}

static void test_nm_no_forbidden_calls(void **state)
{
    int bad = 0, objects;
    (void)state;
    objects = nm_scan(check_undefined, &bad);
    print_message("nm: %d core/KissFFT objects checked for allocator, stdio and exit references\n", objects);
    assert_true(objects >= 12); /* every core source plus KissFFT: not vacuous */
    assert_int_equal(bad, 0);
}

/* A symbol in a writable section is mutable global state. nm alone cannot
 * tell .data from .data.rel.ro (both 'd'), so this reads objdump -t. */
static int writable_section(const char *sec)
{
    if (strncmp(sec, ".data.rel.ro", 12) == 0) return 0;
    return strncmp(sec, ".data", 5) == 0 || strncmp(sec, ".bss", 4) == 0 || strncmp(sec, ".sdata", 6) == 0 ||
           strncmp(sec, ".sbss", 5) == 0 || strncmp(sec, ".tdata", 6) == 0 || strncmp(sec, ".tbss", 5) == 0 ||
           strcmp(sec, "*COM*") == 0;
}

static void test_nm_no_writable_data(void **state)
{
    char cmd[1024], line[2048], file[512] = "";
    FILE *p;
    int bad = 0, objects = 0, symbols = 0;
    (void)state;
    snprintf(cmd, sizeof cmd, "objdump -t -w %s/core/*.o %s/kiss/*.o 2>&1", build_dir(), build_dir());
    p = popen(cmd, "r");
    if (!p) fail_msg("cannot run objdump: %s", strerror(errno));
    while (fgets(line, sizeof line, p)) {
        char *tab = strchr(line, '\t'), *sec, *name, *e;
        size_t n = strlen(line);
        if (n && line[n - 1] == '\n') line[--n] = '\0';
        if (strstr(line, ":     file format")) {
            snprintf(file, sizeof file, "%.*s", (int)(strstr(line, ":     file format") - line), line);
            objects++;
            continue;
        }
        if (!tab) continue;
        /* "VALUE FLAGS SECTION\tSIZE NAME" */
        *tab = '\0';
        e = tab;
        while (e > line && e[-1] == ' ') *--e = '\0';
        sec = strrchr(line, ' ');
        sec = sec ? sec + 1 : line;
        name = strchr(tab + 1, ' ');
        name = name ? name + 1 : tab + 1;
        symbols++;
        if (strcmp(name, sec) == 0) continue; /* the section's own symbol */
        if (writable_section(sec)) {
            print_message("%s: %s in writable section %s\n", file, name, sec);
            bad++;
        }
    }
    if (pclose(p) != 0) {
        print_message("objdump failed (binutils installed? %s/core built?)\n", build_dir());
        bad++;
    }
    print_message("objdump: %d objects, %d symbols checked for writable data\n", objects, symbols);
    assert_true(objects >= 12);
    assert_true(symbols > 100);
    assert_int_equal(bad, 0);
}

/* ----------------------------------------------------- (b) noalloc run */

typedef void (*arm_fn)(int);
typedef long (*count_fn)(void);

static void stage(const char *s)
{
    /* write(2), not stdio: stdio may allocate */
    ssize_t r = write(2, s, strlen(s));
    (void)r;
}

/* Every API entry point that a firmware would call per frame, armed.
 * Returns 0 on success (an allocation aborts the process). */
static int armed_body(arm_fn arm, count_fn count)
{
    enum { Wd = 256, Ht = 200 };
    static const char cal_text[] = "dhpsf-calibration 1\nunits z_mm theta_deg p_px\nsigma_px 1.3\n"
                                   "theta_range 5 175\np_range 6.5 7.5\nsuggest tile 64\nsuggest q 4\n"
                                   "samples 3\n950 5 6.5\n1000 90 7\n1050 175 7.5\nend\n";
    dhpsf_calib_buf *cb = (dhpsf_calib_buf *)tu_xmalloc(sizeof *cb);
    char *text = (char *)tu_xmalloc(65536);
    tu_calib tc;
    dhpsf_config cfg = tu_config(Wd, 64, 4), cfg3;
    size_t sz, sz3;
    unsigned char *ws_raw, *ws, *ws3_raw, *ws3;
    float *src = tu_image(Wd, Ht), *img = tu_image(Wd, Ht), *depth = tu_image(Wd, Ht), *restored = tu_image(Wd, Ht);
    uint16_t *u16 = (uint16_t *)tu_xmalloc(sizeof(uint16_t) * Wd * Ht);
    unsigned char *rgb = (unsigned char *)tu_xmalloc((size_t)Wd * Ht * 3);
    dhpsf_tile *tiles = (dhpsf_tile *)tu_xmalloc(sizeof(dhpsf_tile) * 4096);
    tu_capture cap;
    dhpsf_framebuf fb;
    dhpsf_sink sink, fsink;
    dhpsf_ctx *ctx = NULL, *ctx3 = NULL, *ctx_mt = NULL;
    dhpsf_threads *pool = dhpsf_threads_create(2);
    dhpsf_config cfg_mt;
    size_t sz_mt;
    unsigned char *ws_mt_raw, *ws_mt;
    dhpsf_band band;
    dhpsf_grid g;
    dhpsf_tile t;
    float p;
    int i, y, rc = 0, c;

    tu_calib_default(&tc);
    tu_texture_leaves(src, Wd, Ht, 0.0f, 250.0f, 3);
    tu_render_pair(src, img, Wd, Ht, 70.0, 6.9, 1.3);
    for (i = 0; i < Wd * Ht; i++)
        for (c = 0; c < 3; c++) rgb[(size_t)i * 3 + c] = (unsigned char)(img[i] < 0 ? 0 : img[i] > 255 ? 255 : img[i]);
    tu_to_u16(img, Wd, Ht, Wd, u16);
    cfg3 = cfg;
    cfg3.planes = 3;
    sz = dhpsf_workspace_size(&cfg, &tc.cal);
    sz3 = dhpsf_workspace_size(&cfg3, &tc.cal);
    ws_raw = (unsigned char *)tu_xmalloc(sz + 64);
    ws3_raw = (unsigned char *)tu_xmalloc(sz3 + 64);
    ws = ws_raw + (64 - (uintptr_t)ws_raw % 64) % 64;
    ws3 = ws3_raw + (64 - (uintptr_t)ws3_raw % 64) % 64;
    cfg_mt = cfg3;
    cfg_mt.workers = 2;
    sz_mt = dhpsf_workspace_size(&cfg_mt, &tc.cal);
    ws_mt_raw = (unsigned char *)tu_xmalloc(sz_mt + 64);
    ws_mt = ws_mt_raw + (64 - (uintptr_t)ws_mt_raw % 64) % 64;
    if (!pool) { fprintf(stderr, "noalloc: no pthread runner\n"); return 18; }
    tu_capture_init(&cap, Wd, Ht, 1, 64, 64);
    memset(&fb, 0, sizeof fb);
    fb.width = Wd; fb.height = Ht;
    fb.depth_mm = depth; fb.depth_stride = Wd;
    fb.restored[0] = restored; fb.restored_stride = Wd;
    fb.tiles = tiles; fb.tiles_cols = 64; fb.tiles_rows = 64;

    arm(1); /* ------------------------------------------------ armed */
    stage("noalloc: calib parse/format/z\n");
    if (dhpsf_calib_parse(cal_text, sizeof cal_text - 1, cb, NULL) != DHPSF_OK) rc = 1;
    if (dhpsf_calib_format(&cb->cal, text, 65536) <= 0) rc = 2;
    if (dhpsf_calib_format(&cb->cal, NULL, 0) <= 0) rc = 2;
    if (!(dhpsf_calib_z(&cb->cal, 45.0f, &p) > 0.0f)) rc = 3;
    stage("noalloc: workspace size, init\n");
    if (dhpsf_workspace_size(&cfg, &tc.cal) != sz) rc = 4;
    if (dhpsf_init(ws, sz, &cfg, &tc.cal, &ctx) != DHPSF_OK) rc = 5;
    if (dhpsf_init(ws3, sz3, &cfg3, &tc.cal, &ctx3) != DHPSF_OK) rc = 5;
    if (dhpsf_init(ws_mt, sz_mt, &cfg_mt, &tc.cal, &ctx_mt) != DHPSF_OK) rc = 5;
    if (rc) goto out;
    stage("noalloc: process_frame (float or u16, framebuf sink)\n");
    dhpsf_framebuf_sink(&fb, &fsink);
    band = tu_band_f32(img, Wd, Ht, Wd);
    if (tu_fixed()) { /* no float samples in the fixed build */
        band.type = DHPSF_SAMPLE_U16;
        band.plane[0] = u16;
        band.row_stride = 2 * Wd;
    }
    if (dhpsf_process_frame(ctx, &band, &fsink) != DHPSF_OK) rc = 6;
    stage("noalloc: streaming bands of 7 rows\n");
    if (dhpsf_grid_for(ctx, Ht, &g) != DHPSF_OK || g.cols > 64 || g.rows > 64) rc = 12;
    cap.grid_cols = g.cols; /* capacity allocated for 64 x 64 */
    cap.grid_rows = g.rows;
    tu_capture_sink(&cap, &sink);
    if (dhpsf_frame_begin(ctx, Ht, &sink) != DHPSF_OK) rc = 7;
    for (y = 0; y < Ht; y += 7) {
        band = tu_band_f32(img + (size_t)y * Wd, Wd, y + 7 <= Ht ? 7 : Ht - y, Wd);
        band.type = DHPSF_SAMPLE_U16;
        band.plane[0] = u16 + (size_t)y * Wd;
        band.row_stride = 2 * Wd;
        if (dhpsf_push_rows(ctx, &band) != DHPSF_OK) rc = 8;
    }
    if (dhpsf_frame_end(ctx) != DHPSF_OK) rc = 9;
    stage("noalloc: RGB u8 interleaved\n");
    memset(&band, 0, sizeof band);
    band.width = Wd; band.rows = Ht; band.planes = 3; band.type = DHPSF_SAMPLE_U8;
    for (c = 0; c < 3; c++) band.plane[c] = rgb + c;
    band.pixel_stride = 3;
    band.row_stride = (size_t)Wd * 3;
    if (dhpsf_process_frame(ctx3, &band, NULL) != DHPSF_OK) rc = 10;
    stage("noalloc: RGB through the pthread runner, 2 workers\n");
    if (dhpsf_set_runner(ctx_mt, dhpsf_threads_run, pool) != DHPSF_OK) rc = 19;
    if (dhpsf_process_frame(ctx_mt, &band, NULL) != DHPSF_OK) rc = 19;
    stage("noalloc: estimate_tile, grid_for, errors\n");
    if (dhpsf_estimate_tile(ctx, img, Wd, &t) != DHPSF_OK) rc = 11;
    if (dhpsf_grid_for(ctx, Ht, &g) != DHPSF_OK) rc = 12;
    if (dhpsf_frame_begin(ctx, 10, NULL) != DHPSF_ERR_FRAME_SIZE) rc = 13;
    if (!dhpsf_strerror(DHPSF_ERR_STATE) || !dhpsf_get_config(ctx)) rc = 14;
    arm(0); /* -------------------------------------------- disarmed */
    if (count && count() != 0) rc = 15;
    if (!rc && (cap.errors || !tu_capture_complete(&cap, 0) || fb.overflow)) rc = 16;
    if (!rc) {
        int valid = 0;
        for (i = 0; i < g.cols * g.rows; i++) valid += cap.tiles[i].valid;
        if (valid == 0) rc = 17; /* the armed run did real work */
    }
out:
    if (rc) fprintf(stderr, "noalloc: armed run failed at step %d\n", rc);
    tu_capture_free(&cap);
    free(cb); free(text); free(src); free(img); free(depth); free(restored); free(rgb); free(tiles);
    free(ws_raw); free(ws3_raw); free(ws_mt_raw); free(u16);
    dhpsf_threads_destroy(pool);
    return rc;
}

static const char *noalloc_path(void)
{
    static char path[4096];
    char exe[2048];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
        char *slash;
        exe[n] = '\0';
        slash = strrchr(exe, '/');
        if (slash) {
            *slash = '\0';
            snprintf(path, sizeof path, "%s/noalloc.so", exe);
            if (access(path, R_OK) == 0) return path;
        }
    }
    snprintf(path, sizeof path, "%s/tests/noalloc.so", build_dir());
    return path;
}

/* Re-executes this binary with the preload and NOALLOC_CHILD=mode; returns
 * the wait status. */
static int run_child(const char *mode)
{
    const char *so = noalloc_path();
    char exe[2048];
    ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    pid_t pid;
    int st = 0;
    if (access(so, R_OK) != 0) fail_msg("%s missing: build it with make %s", so, so);
    if (n <= 0) fail_msg("cannot find own executable");
    exe[n] = '\0';
    fflush(stdout);
    fflush(stderr);
    pid = fork();
    if (pid < 0) fail_msg("fork: %s", strerror(errno));
    if (pid == 0) {
        setenv("LD_PRELOAD", so, 1);
        setenv("NOALLOC_CHILD", mode, 1);
        execl(exe, exe, (char *)NULL);
        _exit(127);
    }
    if (waitpid(pid, &st, 0) != pid) fail_msg("waitpid: %s", strerror(errno));
    return st;
}

/* The preload works: an allocation while armed kills the child by SIGABRT. */
static void test_preload_aborts(void **state)
{
    int st;
    (void)state;
    st = run_child("selftest");
    assert_true(WIFSIGNALED(st));
    assert_int_equal(WTERMSIG(st), SIGABRT);
}

static void test_processing_does_not_allocate(void **state)
{
    arm_fn arm = (arm_fn)(uintptr_t)dlsym(RTLD_DEFAULT, "noalloc_arm");
    count_fn count = (count_fn)(uintptr_t)dlsym(RTLD_DEFAULT, "noalloc_count");
    (void)state;
    if (arm) { /* already preloaded: in process */
        assert_int_equal(armed_body(arm, count), 0);
    } else {
        int st = run_child("run");
        if (WIFSIGNALED(st)) fail_msg("armed child killed by signal %d (an allocation?)", WTERMSIG(st));
        assert_true(WIFEXITED(st));
        assert_int_equal(WEXITSTATUS(st), 0);
    }
}

int main(void)
{
    const char *child = getenv("NOALLOC_CHILD");
    if (child) {
        arm_fn arm = (arm_fn)(uintptr_t)dlsym(RTLD_DEFAULT, "noalloc_arm");
        count_fn count = (count_fn)(uintptr_t)dlsym(RTLD_DEFAULT, "noalloc_count");
        unsetenv("NOALLOC_CHILD");
        if (!arm) {
            fprintf(stderr, "noalloc child: noalloc.so not preloaded\n");
            return 3;
        }
        if (strcmp(child, "selftest") == 0) {
            void *volatile p;
            arm(1);
            p = malloc(16); /* must abort here */
            arm(0);
            free(p);
            return 0;
        }
        return armed_body(arm, count);
    }
    {
        const struct CMUnitTest tests[] = {
            cmocka_unit_test(test_nm_no_forbidden_calls),
            cmocka_unit_test(test_nm_no_writable_data),
            cmocka_unit_test(test_preload_aborts),
            cmocka_unit_test(test_processing_does_not_allocate),
        };
        return cmocka_run_group_tests(tests, NULL, NULL);
    }
}
