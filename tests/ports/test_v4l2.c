/* The V4L2 port against a strict fake driver, with the C library's system
 * calls wrapped at link time (-Wl,--wrap=open,...: see mk/v4l2.mk): the port
 * runs its real code path, open/ioctl/mmap/poll/close land in
 * tests/ports/fakev4l2/fakedev.c for the fake path and in the C library for any
 * other. Covers negotiation (a driver that changes size and stride),
 * buffer cycling, EINTR/EAGAIN, ENODEV/EIO mid-stream, corrupt and short
 * frames, multi-planar devices, unsupported formats, every error path's
 * clean-up, timeouts, cancelling, and frames into the core. */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>
#include <cmocka.h>

#include "dhpsf/capture.h"
#include "dhpsf/pixfmt.h"
#include "fakedev.h"
#include "v4l2/dhpsf_v4l2.h"

#define DEV "/dev/video0"

/* ------------------------------------------------------------- wrappers */

int __real_open(const char *path, int flags, ...);
int __real_open64(const char *path, int flags, ...);
int __real___open_2(const char *path, int flags);
int __real___open64_2(const char *path, int flags);
int __real_close(int fd);
int __real_ioctl(int fd, unsigned long req, ...);
void *__real_mmap(void *a, size_t n, int prot, int flags, int fd, off_t off);
void *__real_mmap64(void *a, size_t n, int prot, int flags, int fd, off64_t off);
int __real_munmap(void *a, size_t n);
int __real_poll(struct pollfd *f, nfds_t n, int t);
int __real___poll_chk(struct pollfd *f, nfds_t n, int t, size_t len);

static int wrapped_calls; /* calls that reached a wrapper: the port uses the libc names */

static int mode_of(int flags, va_list ap)
{
    return (flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE ? va_arg(ap, int) : 0;
}

int __wrap_open(const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_of(flags, ap);
    va_end(ap);
    wrapped_calls++;
    if (fakedev_is_path(path)) return fakedev_open(path, flags);
    return __real_open(path, flags, mode);
}

int __wrap_open64(const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_of(flags, ap);
    va_end(ap);
    wrapped_calls++;
    if (fakedev_is_path(path)) return fakedev_open(path, flags);
    return __real_open64(path, flags, mode);
}

int __wrap___open_2(const char *path, int flags)
{
    wrapped_calls++;
    if (fakedev_is_path(path)) return fakedev_open(path, flags);
    return __real___open_2(path, flags);
}

int __wrap___open64_2(const char *path, int flags)
{
    wrapped_calls++;
    if (fakedev_is_path(path)) return fakedev_open(path, flags);
    return __real___open64_2(path, flags);
}

int __wrap_close(int fd)
{
    wrapped_calls++;
    if (fakedev_is_fd(fd)) return fakedev_close(fd);
    return __real_close(fd);
}

int __wrap_ioctl(int fd, unsigned long req, ...)
{
    va_list ap;
    void *arg;
    va_start(ap, req);
    arg = va_arg(ap, void *);
    va_end(ap);
    wrapped_calls++;
    if (fakedev_is_fd(fd)) return fakedev_ioctl(fd, req, arg);
    return __real_ioctl(fd, req, arg);
}

void *__wrap_mmap(void *a, size_t n, int prot, int flags, int fd, off_t off)
{
    wrapped_calls++;
    if (fakedev_is_fd(fd)) return fakedev_mmap(a, n, prot, flags, fd, (int64_t)off);
    return __real_mmap(a, n, prot, flags, fd, off);
}

void *__wrap_mmap64(void *a, size_t n, int prot, int flags, int fd, off64_t off)
{
    wrapped_calls++;
    if (fakedev_is_fd(fd)) return fakedev_mmap(a, n, prot, flags, fd, (int64_t)off);
    return __real_mmap64(a, n, prot, flags, fd, off);
}

int __wrap_munmap(void *a, size_t n)
{
    wrapped_calls++;
    if (fakedev_is_mapping(a)) return fakedev_munmap(a, n);
    return __real_munmap(a, n);
}

static int has_fake(const struct pollfd *f, nfds_t n)
{
    nfds_t i;
    for (i = 0; i < n; i++)
        if (fakedev_is_fd(f[i].fd)) return 1;
    return 0;
}

int __wrap_poll(struct pollfd *f, nfds_t n, int t)
{
    wrapped_calls++;
    if (has_fake(f, n)) return fakedev_poll(f, n, t);
    return __real_poll(f, n, t);
}

int __wrap___poll_chk(struct pollfd *f, nfds_t n, int t, size_t len)
{
    wrapped_calls++;
    if (has_fake(f, n)) return fakedev_poll(f, n, t);
    return __real___poll_chk(f, n, t, len);
}

/* The model's own needs go straight to the C library. */
static int m_close(int fd) { return __real_close(fd); }
static void *m_mmap(void *a, size_t n, int p, int f, int fd, int64_t o) { return __real_mmap64(a, n, p, f, fd, (off64_t)o); }
static int m_munmap(void *a, size_t n) { return __real_munmap(a, n); }
static int m_poll(struct pollfd *f, nfds_t n, int t) { return __real_poll(f, n, t); }
static const fakedev_sys model_sys = {m_close, m_mmap, m_munmap, m_poll};

/* -------------------------------------------------------------- helpers */

static fakedev_config C;

/* The default small device: 64x48, every format, 3 buffers, stride padded. */
static void dev(const char *faults)
{
    char err[256];
    fakedev_defaults(&C);
    C.native_w = 64;
    C.native_h = 48;
    if (faults) assert_int_equal(fakedev_parse_faults(&C, faults, err, sizeof err), 0);
}

static void dev_start(void) { fakedev_init(&C, &model_sys); }

static void assert_clean(void)
{
    char msg[256];
    if (fakedev_leaks(msg, sizeof msg)) fail_msg("the port left something behind: %s", msg);
}

static dhpsf_capture *open_ok(const dhpsf_capture_config *cfg)
{
    dhpsf_capture *cap = NULL;
    char err[256];
    dhpsf_err e = dhpsf_capture_open(&cap, DHPSF_CAPTURE_V4L2, DEV, cfg, err, sizeof err);
    if (e != DHPSF_OK) fail_msg("open: %s (%s)", dhpsf_strerror(e), err);
    assert_non_null(cap);
    return cap;
}

static dhpsf_capture_config formats_cfg(const uint32_t *f, int n)
{
    dhpsf_capture_config c;
    memset(&c, 0, sizeof c);
    c.formats = f;
    c.n_formats = n;
    return c;
}

/* Every pixel of a GREY/mono-8 frame is the model's pattern, padding untouched. */
static void check_grey(const dhpsf_capture_frame *f)
{
    int x, y;
    for (y = 0; y < f->height; y++) {
        const uint8_t *row = f->plane[0].data + (size_t)y * f->plane[0].stride;
        for (x = 0; x < f->width; x++)
            if (row[x] != fakedev_scale(fakedev_pattern(x, y, f->sequence), 16, 8))
                fail_msg("frame %u pixel (%d,%d) = %u", f->sequence, x, y, row[x]);
        for (x = f->width; x < (int)f->plane[0].stride; x++) assert_int_equal(row[x], FAKEDEV_MARKER);
    }
}

static int expect_open_error(const dhpsf_capture_config *cfg, const char *path, dhpsf_err want, const char *text)
{
    dhpsf_capture *cap = (dhpsf_capture *)1;
    char err[512];
    dhpsf_err e = dhpsf_capture_open(&cap, DHPSF_CAPTURE_V4L2, path, cfg, err, sizeof err);
    assert_null(cap);
    if (e != want) fail_msg("open gave %s (%s), want %s", dhpsf_strerror(e), err, dhpsf_strerror(want));
    if (text && !strstr(err, text)) fail_msg("message '%s' lacks '%s'", err, text);
    assert_null(strchr(err, '\n'));
    assert_clean();
    return 0;
}

/* ---------------------------------------------------------------- tests */

static void test_size_and_stride_from_driver(void **state)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(grey, 1);
    const dhpsf_capture_info *in;
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    (void)state;
    /* asks more than the sensor has: clamped */
    dev(NULL);
    dev_start();
    cfg.width = 1000;
    cfg.height = 1000;
    cap = open_ok(&cfg);
    in = dhpsf_capture_get_info(cap);
    assert_int_equal(in->width, 64);
    assert_int_equal(in->height, 48);
    assert_int_equal(in->fourcc, DHPSF_PIX_GREY);
    assert_int_equal(in->stride[0], 104); /* roundup(64 + 40, 8) */
    assert_int_equal(in->buffers, 3);     /* 4 asked */
    assert_string_equal(in->driver, "fakev4l2");
    assert_int_equal(in->multiplanar, 0);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.width, 64);
    assert_int_equal(f.plane[0].stride, 104);
    assert_true(f.flags & DHPSF_FRAME_TS_MONOTONIC);
    check_grey(&f);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    dhpsf_capture_close(cap);
    assert_clean();

    /* an odd size: rounded down to the driver's 8x2 step, an odd pad */
    dev(NULL);
    C.pad = 3;
    C.align = 1;
    dev_start();
    cfg.width = 61;
    cfg.height = 37;
    cap = open_ok(&cfg);
    in = dhpsf_capture_get_info(cap);
    assert_int_equal(in->width, 56);
    assert_int_equal(in->height, 36);
    assert_int_equal(in->stride[0], 59);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    check_grey(&f);
    dhpsf_capture_close(cap); /* with a frame still held */
    assert_clean();
}

static void test_buffer_cycling(void **state)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(grey, 1);
    dhpsf_capture *cap;
    dhpsf_capture_frame f, held[3];
    fakedev_report rep;
    int i;
    (void)state;
    dev(NULL);
    dev_start();
    cfg.buffers = 8; /* the driver grants 3 */
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_get_info(cap)->buffers, 3);
    fakedev_get_report(&rep);
    assert_int_equal(rep.maps, 3);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    for (i = 0; i < 20; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
        assert_int_equal(f.sequence, (uint32_t)i);
        assert_int_equal(f.index, i % 3); /* FIFO through every buffer */
        check_grey(&f);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    /* holding every buffer: the next one cannot come */
    for (i = 0; i < 3; i++) assert_int_equal(dhpsf_capture_next(cap, &held[i], 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 10), DHPSF_ERR_STATE);
    assert_int_equal(dhpsf_capture_release(cap, &held[1]), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &held[1]), DHPSF_ERR_ARG); /* twice */
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.index, held[1].index);
    check_grey(&held[0]); /* a held frame is not overwritten */
    assert_int_equal(dhpsf_capture_get_stats(cap)->delivered, 24);
    assert_int_equal(dhpsf_capture_get_stats(cap)->dropped, 0);
    /* stop, start again */
    assert_int_equal(dhpsf_capture_stop(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 10), DHPSF_ERR_STATE);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    check_grey(&f);
    dhpsf_capture_close(cap);
    fakedev_get_report(&rep);
    assert_int_equal(rep.unmaps, 3);
    assert_clean();
}

static void test_too_few_buffers(void **state)
{
    (void)state;
    dev(NULL);
    C.max_buffers = 1;
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "granted 1 buffers");
}

static void test_eintr_eagain_retried(void **state)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    const dhpsf_capture_stats *st;
    int i;
    (void)state;
    dev("s_fmt:1=EINTR,qbuf:2=EINTR,poll:1=EINTR,poll:3=EAGAIN,dqbuf:1=EINTR,dqbuf:2=EAGAIN,dqbuf:4=EAGAIN");
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    for (i = 0; i < 4; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
        assert_int_equal(f.sequence, (uint32_t)i);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    st = dhpsf_capture_get_stats(cap);
    assert_true(st->retried_eintr >= 4);
    assert_true(st->retried_eagain >= 3);
    assert_int_equal(st->delivered, 4);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void lost_midstream(const char *faults, const char *errno_text)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(grey, 1);
    dhpsf_capture *cap;
    dhpsf_capture_frame f, keep;
    fakedev_report rep;
    int i;
    dev(faults);
    dev_start();
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    for (i = 0; i < 2; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    assert_int_equal(dhpsf_capture_next(cap, &keep, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_ERR_DEVICE_LOST);
    assert_non_null(strstr(dhpsf_capture_error(cap), "device lost"));
    assert_non_null(strstr(dhpsf_capture_error(cap), errno_text));
    assert_non_null(strstr(dhpsf_capture_error(cap), "after 3 frames"));
    /* the frame delivered before is intact, and stays lost */
    check_grey(&keep);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_ERR_DEVICE_LOST);
    assert_int_equal(dhpsf_capture_get_stats(cap)->delivered, 3);
    dhpsf_capture_close(cap);
    fakedev_get_report(&rep);
    assert_int_equal(rep.closed_streaming, 0);
    assert_clean();
}

static void test_enodev_midstream(void **state)
{
    (void)state;
    lost_midstream("dqbuf:4=ENODEV", "No such device");
}

static void test_eio_midstream(void **state)
{
    (void)state;
    lost_midstream("dqbuf:4=EIO", "Input/output error");
}

static void test_lost_on_release(void **state)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    (void)state;
    dev("qbuf:4=ENODEV"); /* 3 at start, the 4th is the first release */
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_ERR_DEVICE_LOST);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_ERR_DEVICE_LOST);
    dhpsf_capture_close(cap);
    assert_clean();
}

/* Frames with the given sequence numbers (the fake starting at seq0 with
 * `faults`), then the port's count of dropped frames. */
static uint64_t dropped_after(uint32_t seq0, const char *faults, const uint32_t *want, int n)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    uint64_t dropped;
    int i;
    dev(faults);
    C.seq_start = seq0;
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    for (i = 0; i < n; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
        assert_int_equal(f.sequence, want[i]);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    dropped = dhpsf_capture_get_stats(cap)->dropped;
    dhpsf_capture_close(cap);
    assert_clean();
    return dropped;
}

/* A driver that hands out a sequence number twice dropped nothing (the
 * count once went up by 2^32 - 1); the 32-bit counter wraps without a gap. */
static void test_sequence_repeat_and_wrap(void **state)
{
    static const uint32_t repeat[] = {5, 6, 6, 7, 8};
    static const uint32_t wrap[] = {0xfffffffeu, 0xffffffffu, 0, 1};
    static const uint32_t wrap_repeat[] = {0xffffffffu, 0xffffffffu, 0, 1};
    static const uint32_t wrap_drop[] = {0xfffffffeu, 0xffffffffu, 1, 2};
    (void)state;
    assert_int_equal(dropped_after(5, "dqbuf:3=repeat", repeat, 5), 0);
    assert_int_equal(dropped_after(0xfffffffeu, NULL, wrap, 4), 0);
    assert_int_equal(dropped_after(0xffffffffu, "dqbuf:2=repeat", wrap_repeat, 4), 0);
    assert_int_equal(dropped_after(0xfffffffeu, "dqbuf:3=drop", wrap_drop, 4), 1);
}

static void test_corrupt_and_short_skipped(void **state)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(grey, 1);
    static const uint32_t want_seq[] = {0, 4, 5, 7};
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    const dhpsf_capture_stats *st;
    int i;
    (void)state;
    dev("dqbuf:2=error,dqbuf:3=short,dqbuf:4=zero,dqbuf:7=drop");
    dev_start();
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    for (i = 0; i < 4; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
        assert_int_equal(f.sequence, want_seq[i]);
        assert_true(f.plane[0].bytesused >= (size_t)(f.height - 1) * f.plane[0].stride + (size_t)f.width);
        check_grey(&f);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    st = dhpsf_capture_get_stats(cap);
    assert_int_equal(st->skipped_error, 1);
    assert_int_equal(st->skipped_short, 2);
    assert_int_equal(st->dropped, 1);
    assert_int_equal(st->delivered, 4);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void test_only_bad_frames_time_out(void **state)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    (void)state;
    dev("dqbuf:1+=error");
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 50), DHPSF_CAPTURE_TIMEOUT);
    assert_true(dhpsf_capture_get_stats(cap)->skipped_error > 0);
    assert_int_equal(dhpsf_capture_get_stats(cap)->timeouts, 1);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void test_timeout_and_pacing(void **state)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    struct timespec a, b;
    double ms;
    (void)state;
    dev(NULL);
    C.fps = 5; /* a frame every 200 ms */
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    clock_gettime(CLOCK_MONOTONIC, &a);
    assert_int_equal(dhpsf_capture_next(cap, &f, 30), DHPSF_CAPTURE_TIMEOUT);
    clock_gettime(CLOCK_MONOTONIC, &b);
    ms = 1e3 * (double)(b.tv_sec - a.tv_sec) + 1e-6 * (double)(b.tv_nsec - a.tv_nsec);
    assert_true(ms >= 25 && ms < 150);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.sequence, 1);
    dhpsf_capture_close(cap);
    assert_clean();
}

static volatile sig_atomic_t cancel_flag;
static void on_alarm(int s)
{
    (void)s;
    cancel_flag = 1;
}

static void test_cancel_while_waiting(void **state)
{
    dhpsf_capture_config cfg;
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    struct sigaction sa;
    struct itimerval it;
    struct timespec a, b;
    double ms;
    (void)state;
    dev(NULL);
    C.fps = 0.2; /* nothing for 5 s after the first frame */
    dev_start();
    memset(&cfg, 0, sizeof cfg);
    cfg.cancel = &cancel_flag;
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_alarm;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGALRM, &sa, NULL);
    memset(&it, 0, sizeof it);
    it.it_value.tv_usec = 50000;
    cancel_flag = 0;
    clock_gettime(CLOCK_MONOTONIC, &a);
    setitimer(ITIMER_REAL, &it, NULL);
    assert_int_equal(dhpsf_capture_next(cap, &f, 4000), DHPSF_CAPTURE_CANCELLED);
    clock_gettime(CLOCK_MONOTONIC, &b);
    ms = 1e3 * (double)(b.tv_sec - a.tv_sec) + 1e-6 * (double)(b.tv_nsec - a.tv_nsec);
    assert_true(ms < 1000);
    assert_true(dhpsf_capture_get_stats(cap)->retried_eintr >= 1);
    signal(SIGALRM, SIG_DFL);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void test_multiplanar(void **state)
{
    static const uint32_t nm12[] = {DHPSF_PIX_NV12M};
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(nm12, 1);
    const dhpsf_capture_info *in;
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    int x, y;
    (void)state;
    dev(NULL);
    C.mplane = 1;
    dev_start();
    cap = open_ok(&cfg);
    in = dhpsf_capture_get_info(cap);
    assert_int_equal(in->multiplanar, 1);
    assert_int_equal(in->mem_planes, 2);
    assert_int_equal(in->stride[0], 104);
    assert_int_equal(in->stride[1], 104);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.mem_planes, 2);
    check_grey(&f); /* the Y plane */
    assert_true(f.plane[1].bytesused >= 23 * 104 + 64);
    for (y = 0; y < 24; y++)
        for (x = 0; x < 64; x++) assert_int_equal(f.plane[1].data[(size_t)y * f.plane[1].stride + (size_t)x], 128);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    dhpsf_capture_close(cap);
    assert_clean();

    /* a one-plane format through the multi-planar API */
    dev(NULL);
    C.mplane = 1;
    dev_start();
    cfg = formats_cfg(grey, 1);
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_get_info(cap)->mem_planes, 1);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    check_grey(&f);
    dhpsf_capture_close(cap);
    assert_clean();

    /* multi-planar short frame: plane 1 truncated */
    dev("dqbuf:1=zero");
    C.mplane = 1;
    dev_start();
    cfg = formats_cfg(nm12, 1);
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.sequence, 1);
    assert_int_equal(dhpsf_capture_get_stats(cap)->skipped_short, 1);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void test_unsupported_formats(void **state)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    static const uint32_t mjpg[] = {DHPSF_FOURCC('M', 'J', 'P', 'G')};
    dhpsf_capture_config cfg;
    char err[256];
    (void)state;
    dev(NULL);
    assert_int_equal(fakedev_parse_formats(&C, "MJPG,H264", err, sizeof err), 0);
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_FORMAT, "offers: MJPG H264");
    /* the device has formats, but not the one asked for */
    dev(NULL);
    assert_int_equal(fakedev_parse_formats(&C, "YUYV", err, sizeof err), 0);
    dev_start();
    cfg = formats_cfg(grey, 1);
    expect_open_error(&cfg, DEV, DHPSF_ERR_FORMAT, "does not capture GREY (it offers: YUYV)");
    /* asking for a format the library cannot convert */
    dev_start();
    cfg = formats_cfg(mjpg, 1);
    expect_open_error(&cfg, DEV, DHPSF_ERR_FORMAT, "'MJPG' is not one dhpsf can convert");
}

static void test_no_enum_fmt_substitution(void **state)
{
    static const uint32_t prefs[] = {DHPSF_PIX_GREY, DHPSF_PIX_YUYV};
    dhpsf_capture_config cfg = formats_cfg(prefs, 2);
    dhpsf_capture *cap;
    char err[256];
    (void)state;
    dev(NULL);
    C.enum_fmt_enotty = 1;
    assert_int_equal(fakedev_parse_formats(&C, "YUYV", err, sizeof err), 0);
    dev_start();
    cap = open_ok(&cfg); /* S_FMT GREY comes back as YUYV: not taken */
    assert_int_equal(dhpsf_capture_get_info(cap)->fourcc, DHPSF_PIX_YUYV);
    assert_int_equal(dhpsf_capture_get_info(cap)->stride[0], 168);
    dhpsf_capture_close(cap);
    assert_clean();
}

static void test_not_a_capture_device(void **state)
{
    int before;
    (void)state;
    dev(NULL);
    C.no_capture = 1;
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "not a video capture device (driver 'fakev4l2'");
    dev(NULL);
    C.no_streaming = 1;
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "no streaming I/O");
    dev("querycap:1=ENOTTY");
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "not a V4L2 device");
    dev("open:1=EBUSY");
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "cannot open: Device or resource busy");
    /* a path that does not exist goes to the real open */
    before = wrapped_calls;
    expect_open_error(NULL, "/nonexistent/video9", DHPSF_ERR_IO, "/nonexistent/video9: cannot open: No such file");
    assert_true(wrapped_calls > before);
    /* a file that is no device: the real ioctl says ENOTTY */
    expect_open_error(NULL, "/dev/null", DHPSF_ERR_IO, "not a V4L2 device");
}

static void test_error_paths_release_everything(void **state)
{
    static const char *const opens[] = {"mmap:2=ENOMEM", "querybuf:3=EINVAL", "reqbufs:1=EBUSY", "s_fmt:1=EBUSY",
                                        "g_fmt:1=EIO", "mmap:1=ENODEV"};
    static const dhpsf_err want[] = {DHPSF_ERR_IO, DHPSF_ERR_IO, DHPSF_ERR_IO, DHPSF_ERR_IO, DHPSF_ERR_DEVICE_LOST,
                                     DHPSF_ERR_DEVICE_LOST};
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    fakedev_report rep;
    size_t i;
    (void)state;
    for (i = 0; i < sizeof opens / sizeof opens[0]; i++) {
        dev(opens[i]);
        dev_start();
        expect_open_error(NULL, DEV, want[i], NULL);
        fakedev_get_report(&rep);
        assert_int_equal(rep.maps, rep.unmaps);
    }
    dev("s_fmt:1=EBUSY");
    dev_start();
    expect_open_error(NULL, DEV, DHPSF_ERR_IO, "device busy");
    /* start fails: STREAMON refused, then QBUF refused */
    dev("streamon:1=EINVAL");
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_IO);
    assert_non_null(strstr(dhpsf_capture_error(cap), "VIDIOC_STREAMON"));
    dhpsf_capture_close(cap);
    assert_clean();
    dev("qbuf:2=EINVAL");
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_IO);
    dhpsf_capture_close(cap);
    assert_clean();
    /* an unexpected DQBUF error is an I/O error, not a loss */
    dev("dqbuf:2=EINVAL");
    dev_start();
    cap = open_ok(NULL);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_ERR_IO);
    /* a failing STREAMOFF still counts as stopped; close cleans up */
    dhpsf_capture_close(cap);
    assert_clean();
    /* bad arguments */
    assert_int_equal(dhpsf_capture_open(NULL, DHPSF_CAPTURE_V4L2, DEV, NULL, NULL, 0), DHPSF_ERR_ARG);
    assert_int_equal(dhpsf_capture_open(&cap, (dhpsf_capture_backend)99, DEV, NULL, NULL, 0), DHPSF_ERR_ARG);
    assert_null(cap);
    dhpsf_capture_close(NULL);
}

/* The port's own table instead of the C library's names. */
static int sys_counts;
static int s_open(const char *p, int f) { sys_counts++; return fakedev_is_path(p) ? fakedev_open(p, f) : -1; }
static int s_close(int fd) { sys_counts++; return fakedev_close(fd); }
static int s_ioctl(int fd, unsigned long r, void *a) { sys_counts++; return fakedev_ioctl(fd, r, a); }
static void *s_mmap(void *a, size_t n, int p, int f, int fd, off_t o)
{
    sys_counts++;
    return fakedev_mmap(a, n, p, f, fd, (int64_t)o);
}
static int s_munmap(void *a, size_t n) { sys_counts++; return fakedev_munmap(a, n); }
static int s_poll(struct pollfd *f, nfds_t n, int t) { sys_counts++; return fakedev_poll(f, n, t); }

static void test_system_call_table(void **state)
{
    static const dhpsf_v4l2_sys sys = {s_open, s_close, s_ioctl, s_mmap, s_munmap, s_poll};
    dhpsf_v4l2_sys bad = sys;
    dhpsf_capture *cap = NULL;
    dhpsf_capture_frame f;
    char err[256];
    int before;
    (void)state;
    dev(NULL);
    dev_start();
    before = wrapped_calls;
    assert_int_equal(dhpsf_v4l2_open(&cap, DEV, NULL, &sys, err, sizeof err), DHPSF_OK);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    dhpsf_capture_close(cap);
    assert_int_equal(wrapped_calls, before); /* nothing went to the C library */
    assert_true(sys_counts > 10);
    assert_clean();
    bad.poll = NULL;
    assert_int_equal(dhpsf_v4l2_open(&cap, DEV, NULL, &bad, err, sizeof err), DHPSF_ERR_ARG);
    assert_true(dhpsf_v4l2_libc()->open != NULL);
}

typedef struct {
    int calls, stop_at;
} run_state;

static int on_frame(void *user, const dhpsf_capture_frame *f)
{
    run_state *s = user;
    check_grey(f);
    return ++s->calls == s->stop_at;
}

static void test_callback_loop(void **state)
{
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = formats_cfg(grey, 1);
    dhpsf_capture *cap;
    run_state s = {0, 0};
    (void)state;
    dev("dqbuf:3=error");
    dev_start();
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_run(cap, 5, 1000, on_frame, &s), DHPSF_OK);
    assert_int_equal(s.calls, 5);
    s.calls = 0;
    s.stop_at = 2;
    assert_int_equal(dhpsf_capture_run(cap, 0, 1000, on_frame, &s), DHPSF_OK);
    assert_int_equal(s.calls, 2);
    assert_int_equal(dhpsf_capture_get_stats(cap)->skipped_error, 1);
    dhpsf_capture_close(cap);
    assert_clean();
}

/* -------------------------------------------------- frames into the core */

typedef struct {
    dhpsf_calib cal;
    float z[21], th[21], p[21];
} calib21;

static void make_calib(calib21 *c)
{
    int i;
    memset(c, 0, sizeof *c);
    for (i = 0; i < 21; i++) {
        c->z[i] = 950.0f + 5.0f * (float)i;
        c->th[i] = 5.0f + 8.5f * (float)i;
        c->p[i] = 6.5f + 0.05f * (float)i;
    }
    c->cal.n = 21;
    c->cal.z_mm = c->z;
    c->cal.theta_deg = c->th;
    c->cal.p_px = c->p;
    c->cal.sigma_px = 1.3f;
    c->cal.theta_min_deg = 5.0f;
    c->cal.theta_max_deg = 175.0f;
    c->cal.p_min_px = 6.5f;
    c->cal.p_max_px = 7.5f;
}

typedef struct {
    dhpsf_tile tiles[64];
    float depth[160 * 128];
    int width;
} outputs;

static void out_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    outputs *o = user;
    (void)plane;
    if (kind == DHPSF_ROW_DEPTH) memcpy(o->depth + (size_t)y * (size_t)o->width, data, sizeof(float) * (size_t)width);
}

static void out_tiles(void *user, int grid_row, const dhpsf_tile *t, int cols)
{
    outputs *o = user;
    memcpy(o->tiles + (size_t)grid_row * (size_t)cols, t, sizeof *t * (size_t)cols);
}

/* Captures one frame of `fourcc` (the model's grey image) and runs it through
 * the core with band_rows; also returns the whole-frame float reference. */
static void process_one(uint32_t fourcc, int band_rows, outputs *o, outputs *ref, int *converted)
{
    static uint16_t img[160 * 128];
    static float scratch[160 * 128], whole[160 * 128];
    dhpsf_capture_config cfg = formats_cfg(&fourcc, 1);
    dhpsf_config dc;
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    dhpsf_pixfmt_image pi;
    dhpsf_band band;
    dhpsf_sink sink = {o, out_row, out_tiles};
    calib21 cal;
    void *ws = NULL;
    dhpsf_ctx *ctx;
    size_t n;
    int i;
    float *planes[3] = {whole, whole, whole};
    for (i = 0; i < 160 * 128; i++) img[i] = (uint16_t)(fakedev_pattern(i % 160, i / 160, 7) >> 8);
    dev(NULL);
    C.native_w = 160;
    C.native_h = 128;
    C.image = img;
    C.image_bits = 8;
    dev_start();
    make_calib(&cal);
    memset(&dc, 0, sizeof dc);
    dc.width = 160;
    dc.tile_w = dc.tile_h = 64;
    dc.q = 4;
    dc.depth_only = 1;
    dc.conf_min = -1.0f; /* every tile with a peak: noise has some */
    dc.tex_min = -1.0f;  /* and no texture test: the fake device's frames are noise */
    n = dhpsf_workspace_size(&dc, &cal.cal);
    assert_true(n > 0);
    assert_int_equal(posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, n), 0);
    assert_int_equal(dhpsf_init(ws, n, &dc, &cal.cal, &ctx), DHPSF_OK);
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    o->width = ref->width = 160;
    assert_true(dhpsf_capture_scratch_floats(fourcc, 160, 1, band_rows) <= sizeof scratch / sizeof scratch[0]);
    assert_int_equal(dhpsf_capture_process(ctx, &f, &sink, band_rows, scratch, sizeof scratch / sizeof scratch[0],
                                           converted),
                     DHPSF_OK);
    /* the reference: the whole frame in one band, read in place or converted
     * at once (as float, or as integers for the fixed-point core) */
    assert_int_equal(dhpsf_capture_frame_image(&f, &pi), DHPSF_OK);
    if (*converted == 0) {
        assert_int_equal(dhpsf_pixfmt_band_direct(&pi, 1, 0, 128, &band), DHPSF_OK);
    } else if (dhpsf_arith() == DHPSF_ARITH_FIXED) {
        static uint16_t whole16[160 * 128];
        uint16_t *p16[3] = {whole16, whole16, whole16};
        assert_int_equal(dhpsf_pixfmt_convert_band_u16(&pi, 1, 0, 128, p16, 160, &band), DHPSF_OK);
    } else {
        assert_int_equal(dhpsf_pixfmt_convert_band(&pi, 1, 0, 128, planes, 160, &band), DHPSF_OK);
    }
    sink.user = ref;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    dhpsf_capture_close(cap);
    assert_clean();
    free(ws);
}

static void test_frames_into_the_core(void **state)
{
    static outputs a, b, r;
    int conv = -1, i, k;
    (void)state;
    /* GREY goes in place, the whole frame as one band */
    process_one(DHPSF_PIX_GREY, 32, &a, &r, &conv);
    assert_int_equal(conv, 0);
    assert_memory_equal(a.tiles, r.tiles, sizeof a.tiles);
    assert_memory_equal(a.depth, r.depth, sizeof a.depth);
    for (i = 0, k = 0; i < 25; i++) k += isfinite(a.tiles[i].z_mm);
    assert_true(k > 0);
    /* YUYV and NV12 in place too (U8, pixel stride 2 / Y plane): same depth as GREY */
    process_one(DHPSF_PIX_YUYV, 32, &b, &r, &conv);
    assert_int_equal(conv, 0);
    assert_memory_equal(a.depth, b.depth, sizeof a.depth);
    process_one(DHPSF_PIX_NV12, 32, &b, &r, &conv);
    assert_int_equal(conv, 0);
    assert_memory_equal(a.depth, b.depth, sizeof a.depth);
    process_one(DHPSF_PIX_Y16, 32, &b, &r, &conv);
    assert_int_equal(conv, 0);
    /* converted formats: band by band equals the whole frame, any band height */
    process_one(DHPSF_PIX_SRGGB10P, 7, &b, &r, &conv);
    assert_int_equal(conv, 1);
    assert_memory_equal(b.tiles, r.tiles, sizeof b.tiles);
    assert_memory_equal(b.depth, r.depth, sizeof b.depth);
    process_one(DHPSF_PIX_SRGGB10, 1, &a, &r, &conv);
    assert_int_equal(conv, 1);
    assert_memory_equal(a.depth, b.depth, sizeof a.depth); /* packed and unpacked agree */
    process_one(DHPSF_PIX_SBGGR12P, 128, &b, &r, &conv);
    assert_int_equal(conv, 1);
    assert_memory_equal(b.depth, r.depth, sizeof b.depth);
}

/* A 16-bit format with an odd stride cannot be read in place: converted. */
static void test_odd_stride_falls_back(void **state)
{
    static uint16_t img[160 * 128];
    static float scratch[160 * 32];
    static const uint32_t y16[] = {DHPSF_PIX_Y16};
    dhpsf_capture_config cfg = formats_cfg(y16, 1);
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    dhpsf_config dc;
    dhpsf_ctx *ctx;
    calib21 cal;
    void *ws = NULL;
    size_t n;
    int conv = -1, i;
    (void)state;
    for (i = 0; i < 160 * 128; i++) img[i] = fakedev_pattern(i % 160, i / 160, 1);
    dev(NULL);
    C.native_w = 160;
    C.native_h = 128;
    C.image = img;
    C.image_bits = 16;
    C.pad = 3;
    C.align = 1;
    dev_start();
    make_calib(&cal);
    memset(&dc, 0, sizeof dc);
    dc.width = 160;
    dc.tile_w = dc.tile_h = 64;
    dc.depth_only = 1;
    n = dhpsf_workspace_size(&dc, &cal.cal);
    assert_int_equal(posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, n), 0);
    assert_int_equal(dhpsf_init(ws, n, &dc, &cal.cal, &ctx), DHPSF_OK);
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_get_info(cap)->stride[0], 323);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(dhpsf_capture_process(ctx, &f, NULL, 32, scratch, 160 * 32, &conv), DHPSF_OK);
    assert_int_equal(conv, 1);
    /* too little scratch is refused, not overrun */
    assert_int_equal(dhpsf_capture_process(ctx, &f, NULL, 32, scratch, 160 * 31, &conv), DHPSF_ERR_SIZE);
    dhpsf_capture_close(cap);
    assert_clean();
    free(ws);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_size_and_stride_from_driver),
        cmocka_unit_test(test_buffer_cycling),
        cmocka_unit_test(test_too_few_buffers),
        cmocka_unit_test(test_eintr_eagain_retried),
        cmocka_unit_test(test_enodev_midstream),
        cmocka_unit_test(test_eio_midstream),
        cmocka_unit_test(test_lost_on_release),
        cmocka_unit_test(test_corrupt_and_short_skipped),
        cmocka_unit_test(test_sequence_repeat_and_wrap),
        cmocka_unit_test(test_only_bad_frames_time_out),
        cmocka_unit_test(test_timeout_and_pacing),
        cmocka_unit_test(test_cancel_while_waiting),
        cmocka_unit_test(test_multiplanar),
        cmocka_unit_test(test_unsupported_formats),
        cmocka_unit_test(test_no_enum_fmt_substitution),
        cmocka_unit_test(test_not_a_capture_device),
        cmocka_unit_test(test_error_paths_release_everything),
        cmocka_unit_test(test_system_call_table),
        cmocka_unit_test(test_callback_loop),
        cmocka_unit_test(test_frames_into_the_core),
        cmocka_unit_test(test_odd_stride_falls_back),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
