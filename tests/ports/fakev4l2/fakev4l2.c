/* fakev4l2.so: a fake V4L2 camera for programs that use the C library's
 * open/ioctl/mmap/poll/close, loaded with LD_PRELOAD. Only the one device
 * path is intercepted (default /dev/video0); everything else goes to the C
 * library. The driver model is fakedev.c (see fakedev.h for its rules).
 *
 *   LD_PRELOAD=build/tests/fakev4l2.so FAKEV4L2_IMAGE=coded.pgm \
 *       build/dhpsf-stream --device /dev/video0 --calib cal.txt --frames 10
 *
 * Environment (all optional):
 *   FAKEV4L2_DEVICE=/dev/video0   the path to intercept
 *   FAKEV4L2_IMAGE=F.pgm          frames show this grey image (P5, 8 or 16 bit); its
 *                                 size is the sensor's; every pixel format renders the
 *                                 same grey value (Bayer: on every site; YUV: neutral
 *                                 chroma; values shifted to the format's bit depth)
 *   FAKEV4L2_SIZE=640x480         sensor size without an image (frames: a hash pattern)
 *   FAKEV4L2_FORMATS=GREY,YUYV    formats offered, in order (default: every one known)
 *   FAKEV4L2_MPLANE=1             a multi-planar capture device
 *   FAKEV4L2_NO_CAPTURE=1         a video output device instead
 *   FAKEV4L2_NO_STREAMING=1       no streaming I/O capability
 *   FAKEV4L2_NO_ENUM=1            VIDIOC_ENUM_FMT unsupported
 *   FAKEV4L2_STEP=8x2             sizes round down to multiples of these
 *   FAKEV4L2_PAD=40 FAKEV4L2_ALIGN=8   bytesperline = roundup(row + PAD, ALIGN)
 *   FAKEV4L2_EXTRA=4096           sizeimage slack past the frame
 *   FAKEV4L2_BUFFERS=3            most buffers granted
 *   FAKEV4L2_FPS=30               the sensor's rate: frame k is captured k/FPS after
 *                                 STREAMON, stamped with that time, and dropped (a gap in
 *                                 the sequence) when no buffer waits for it (default: no
 *                                 rate, a frame for every queued buffer at once)
 *   FAKEV4L2_FAULTS=dqbuf:5=ENODEV,dqbuf:2=error,poll:1=EINTR   (fakedev.h)
 *   FAKEV4L2_LOG=1                every call on stderr
 *   FAKEV4L2_CHECK=0              do not check at exit (default: a program that opened
 *                                 the device and exits with it open, a buffer still
 *                                 mapped or streaming never stopped exits with status 97)
 * A bad variable stops the program at start with status 90.
 * dup() of the device's descriptor gives an alias of the same device (as a
 * real driver's file): GStreamer's v4l2src streams on a dup of the fd it
 * opened. Closing an alias closes only it; fcntl(F_DUPFD) is not followed. */
/* The shim defines open and open64, mmap and mmap64 side by side: neither may
 * be renamed into the other, nor wrapped by the fortified headers. */
#undef _FILE_OFFSET_BITS
#undef _FORTIFY_SOURCE
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include "fakedev.h"

#define EXPORT __attribute__((visibility("default")))

static int (*real_open)(const char *, int, ...);
static int (*real_open64)(const char *, int, ...);
static int (*real_open_2)(const char *, int);
static int (*real_open64_2)(const char *, int);
static int (*real_openat)(int, const char *, int, ...);
static int (*real_openat64)(int, const char *, int, ...);
static int (*real_close)(int);
static int (*real_dup)(int);
static int (*real_ioctl)(int, unsigned long, ...);
static void *(*real_mmap)(void *, size_t, int, int, int, off_t);
static void *(*real_mmap64)(void *, size_t, int, int, int, off64_t);
static int (*real_munmap)(void *, size_t);
static int (*real_poll)(struct pollfd *, nfds_t, int);
static int (*real_poll_chk)(struct pollfd *, nfds_t, int, size_t);

static int state; /* 0 = not yet, 1 = initialising, 2 = ready */
static int check_at_exit = 1;
static uint16_t *image;

__attribute__((noreturn)) static void die(const char *fmt, const char *arg)
{
    fprintf(stderr, "fakev4l2: ");
    fprintf(stderr, fmt, arg);
    fputc('\n', stderr);
    _exit(90);
}

#define RESOLVE(var, name) var = (__typeof__(var))dlsym(RTLD_NEXT, name)

static int sys_close(int fd) { return real_close(fd); }
static void *sys_mmap(void *a, size_t n, int p, int f, int fd, int64_t o) { return real_mmap64 ? real_mmap64(a, n, p, f, fd, (off64_t)o) : real_mmap(a, n, p, f, fd, (off_t)o); }
static int sys_munmap(void *a, size_t n) { return real_munmap(a, n); }
static int sys_poll(struct pollfd *f, nfds_t n, int t) { return real_poll(f, n, t); }

/* P5, 8 or 16 bit (big-endian samples), comments allowed in the header. */
static int read_num(FILE *f, long *v)
{
    int c;
    do {
        c = fgetc(f);
        if (c == '#')
            while (c != '\n' && c != EOF) c = fgetc(f);
    } while (c == ' ' || c == '\t' || c == '\n' || c == '\r');
    if (c < '0' || c > '9') return -1;
    *v = 0;
    while (c >= '0' && c <= '9') {
        *v = *v * 10 + (c - '0');
        if (*v > 1000000) return -1;
        c = fgetc(f);
    }
    return c == ' ' || c == '\t' || c == '\n' || c == '\r' ? 0 : -1;
}

static void load_pgm(const char *path, fakedev_config *cfg)
{
    FILE *f = fopen(path, "rb");
    long w = 0, h = 0, maxval = 0;
    size_t n, i, bps;
    unsigned char *raw;
    int bits = 1;
    if (!f) die("FAKEV4L2_IMAGE=%s: cannot open", path);
    if (fgetc(f) != 'P' || fgetc(f) != '5' || read_num(f, &w) || read_num(f, &h) || read_num(f, &maxval) ||
        w < 1 || h < 1 || maxval < 1 || maxval > 65535)
        die("FAKEV4L2_IMAGE=%s: not a binary PGM (P5)", path);
    bps = maxval < 256 ? 1 : 2;
    n = (size_t)w * (size_t)h;
    raw = malloc(n * bps);
    image = malloc(n * sizeof *image);
    if (!raw || !image) die("FAKEV4L2_IMAGE=%s: out of memory", path);
    if (fread(raw, bps, n, f) != n) die("FAKEV4L2_IMAGE=%s: truncated", path);
    fclose(f);
    for (i = 0; i < n; i++) image[i] = bps == 1 ? raw[i] : (uint16_t)(raw[2 * i] << 8 | raw[2 * i + 1]);
    free(raw);
    while ((1L << bits) - 1 < maxval) bits++;
    cfg->image = image;
    cfg->image_bits = bits;
    cfg->native_w = (int)w;
    cfg->native_h = (int)h;
}

static int env_int(const char *name, int lo, int hi, int *out)
{
    const char *v = getenv(name);
    char *end;
    long x;
    if (!v || !*v) return 0;
    x = strtol(v, &end, 10);
    if (*end || x < lo || x > hi) die("bad %s", name);
    *out = (int)x;
    return 1;
}

static void env_wxh(const char *name, int *w, int *h)
{
    const char *v = getenv(name);
    char *end;
    long a, b;
    if (!v || !*v) return;
    a = strtol(v, &end, 10);
    if (*end != 'x') die("bad %s (want WxH)", name);
    b = strtol(end + 1, &end, 10);
    if (*end || a < 1 || b < 1 || a > 16384 || b > 16384) die("bad %s (want WxH)", name);
    *w = (int)a;
    *h = (int)b;
}

/* the C library's functions (any time: needs no environment) */
static void resolve(void)
{
    static int done;
    if (done) return;
    done = 1;
    RESOLVE(real_open, "open");
    RESOLVE(real_open64, "open64");
    RESOLVE(real_open_2, "__open_2");
    RESOLVE(real_open64_2, "__open64_2");
    RESOLVE(real_openat, "openat");
    RESOLVE(real_openat64, "openat64");
    RESOLVE(real_close, "close");
    RESOLVE(real_dup, "dup");
    RESOLVE(real_ioctl, "ioctl");
    RESOLVE(real_mmap, "mmap");
    RESOLVE(real_mmap64, "mmap64");
    RESOLVE(real_munmap, "munmap");
    RESOLVE(real_poll, "poll");
    RESOLVE(real_poll_chk, "__poll_chk");
}

static void init(void)
{
    fakedev_config cfg;
    fakedev_sys sys;
    char err[256];
    const char *v;
    int flag = 0;
    state = 1;
    resolve();
    if (!real_open || !real_close || !real_ioctl || !real_mmap || !real_munmap || !real_poll)
        die("cannot find the C library's functions%s", "");
    fakedev_defaults(&cfg);
    if ((v = getenv("FAKEV4L2_DEVICE")) && *v) snprintf(cfg.path, sizeof cfg.path, "%s", v);
    env_wxh("FAKEV4L2_SIZE", &cfg.native_w, &cfg.native_h);
    if ((v = getenv("FAKEV4L2_IMAGE")) && *v) load_pgm(v, &cfg);
    if ((v = getenv("FAKEV4L2_FORMATS")) && *v && fakedev_parse_formats(&cfg, v, err, sizeof err) != 0)
        die("FAKEV4L2_FORMATS: %s", err);
    if (env_int("FAKEV4L2_MPLANE", 0, 1, &flag)) cfg.mplane = flag;
    if (env_int("FAKEV4L2_NO_CAPTURE", 0, 1, &flag)) cfg.no_capture = flag;
    if (env_int("FAKEV4L2_NO_STREAMING", 0, 1, &flag)) cfg.no_streaming = flag;
    if (env_int("FAKEV4L2_NO_ENUM", 0, 1, &flag)) cfg.enum_fmt_enotty = flag;
    env_wxh("FAKEV4L2_STEP", &cfg.step_w, &cfg.step_h);
    env_int("FAKEV4L2_PAD", 0, 65536, &cfg.pad);
    env_int("FAKEV4L2_ALIGN", 1, 4096, &cfg.align);
    env_int("FAKEV4L2_EXTRA", 0, 1 << 24, &cfg.extra);
    env_int("FAKEV4L2_BUFFERS", 1, FAKEDEV_MAX_BUFFERS, &cfg.max_buffers);
    if ((v = getenv("FAKEV4L2_FPS")) && *v) {
        char *end;
        cfg.fps = strtod(v, &end);
        if (*end || !(cfg.fps >= 0 && cfg.fps <= 10000)) die("bad FAKEV4L2_FPS%s", "");
    }
    if ((v = getenv("FAKEV4L2_FAULTS")) && fakedev_parse_faults(&cfg, v, err, sizeof err) != 0)
        die("FAKEV4L2_FAULTS: %s", err);
    if (env_int("FAKEV4L2_LOG", 0, 1, &flag)) cfg.log = flag;
    if (env_int("FAKEV4L2_CHECK", 0, 1, &flag)) check_at_exit = flag;
    sys.close = sys_close;
    sys.mmap = sys_mmap;
    sys.munmap = sys_munmap;
    sys.poll = sys_poll;
    fakedev_init(&cfg, &sys);
    state = 2;
}

static int ready(void)
{
    if (state == 0) init();
    return state == 2;
}

/* For the calls on a descriptor or a mapping: before the device was ever set
 * up none can be the device's, so they go to the C library without reading
 * the environment. A sanitizer runtime (make check-sanitize) maps memory from
 * its own start-up in _dl_init, before the C library has set up getenv: the
 * configuration read then would silently be the defaults. Only an open of a
 * path, or our constructor, configures the device. */
static int ready_fd(void)
{
    if (state == 0) {
        resolve();
        return 0;
    }
    return state == 2;
}

/* dup()s of the device's descriptor: each stands for the device it copies */
#define MAX_ALIASES 8
static int alias_fd[MAX_ALIASES], alias_of[MAX_ALIASES], n_aliases;

/* 1 when fd is the device or an alias of it; *fd becomes the device's own. */
static int dev_fd(int *fd)
{
    int i;
    if (fakedev_is_fd(*fd)) return 1;
    for (i = 0; i < n_aliases; i++)
        if (alias_fd[i] == *fd && fakedev_is_fd(alias_of[i])) {
            *fd = alias_of[i];
            return 1;
        }
    return 0;
}

static int drop_alias(int fd)
{
    int i;
    for (i = 0; i < n_aliases; i++)
        if (alias_fd[i] == fd) {
            alias_fd[i] = alias_fd[n_aliases - 1];
            alias_of[i] = alias_of[n_aliases - 1];
            n_aliases--;
            return 1;
        }
    return 0;
}

__attribute__((constructor)) static void fake_ctor(void) { ready(); }

__attribute__((destructor)) static void fake_dtor(void)
{
    fakedev_report r;
    char msg[256];
    if (state != 2 || !check_at_exit) return;
    fakedev_get_report(&r);
    if (r.opens > 0 && fakedev_leaks(msg, sizeof msg)) {
        fprintf(stderr, "fakev4l2: at exit: %s\n", msg);
        _exit(97);
    }
}

static int mode_arg(int flags, va_list ap)
{
    return (flags & O_CREAT) || (flags & O_TMPFILE) == O_TMPFILE ? va_arg(ap, int) : 0;
}

EXPORT int open(const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_arg(flags, ap);
    va_end(ap);
    if (ready() && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_open(path, flags, mode);
}

EXPORT int open64(const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_arg(flags, ap);
    va_end(ap);
    if (ready() && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_open64 ? real_open64(path, flags, mode) : real_open(path, flags, mode);
}

/* What open() becomes under _FORTIFY_SOURCE when flags are not constant. */
EXPORT int __open_2(const char *path, int flags)
{
    if (ready() && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_open_2 ? real_open_2(path, flags) : real_open(path, flags);
}

EXPORT int __open64_2(const char *path, int flags)
{
    if (ready() && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_open64_2 ? real_open64_2(path, flags) : real_open(path, flags);
}

EXPORT int openat(int dirfd, const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_arg(flags, ap);
    va_end(ap);
    if (ready() && path[0] == '/' && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_openat(dirfd, path, flags, mode);
}

EXPORT int openat64(int dirfd, const char *path, int flags, ...)
{
    va_list ap;
    int mode;
    va_start(ap, flags);
    mode = mode_arg(flags, ap);
    va_end(ap);
    if (ready() && path[0] == '/' && fakedev_is_path(path)) return fakedev_open(path, flags);
    return real_openat64 ? real_openat64(dirfd, path, flags, mode) : real_openat(dirfd, path, flags, mode);
}

EXPORT int close(int fd)
{
    if (ready_fd() && fakedev_is_fd(fd)) return fakedev_close(fd);
    drop_alias(fd); /* an alias's own descriptor (an eventfd copy) */
    return real_close(fd);
}

EXPORT int dup(int fd)
{
    int dev = fd, r;
    resolve();
    r = real_dup(fd);
    if (r >= 0 && ready_fd() && dev_fd(&dev)) {
        drop_alias(r);
        if (n_aliases == MAX_ALIASES) {
            real_close(r);
            errno = EMFILE;
            return -1;
        }
        alias_fd[n_aliases] = r;
        alias_of[n_aliases++] = dev;
    }
    return r;
}

EXPORT int ioctl(int fd, unsigned long req, ...)
{
    va_list ap;
    void *arg;
    va_start(ap, req);
    arg = va_arg(ap, void *);
    va_end(ap);
    if (ready_fd() && dev_fd(&fd)) return fakedev_ioctl(fd, req, arg);
    return real_ioctl(fd, req, arg);
}

EXPORT void *mmap(void *addr, size_t len, int prot, int flags, int fd, off_t off)
{
    if (ready_fd() && dev_fd(&fd)) return fakedev_mmap(addr, len, prot, flags, fd, (int64_t)off);
    return real_mmap(addr, len, prot, flags, fd, off);
}

EXPORT void *mmap64(void *addr, size_t len, int prot, int flags, int fd, off64_t off)
{
    if (ready_fd() && dev_fd(&fd)) return fakedev_mmap(addr, len, prot, flags, fd, (int64_t)off);
    return real_mmap64 ? real_mmap64(addr, len, prot, flags, fd, off) : real_mmap(addr, len, prot, flags, fd, (off_t)off);
}

EXPORT int munmap(void *addr, size_t len)
{
    if (ready_fd() && fakedev_is_mapping(addr)) return fakedev_munmap(addr, len);
    return real_munmap(addr, len);
}

static int has_fake(const struct pollfd *fds, nfds_t n)
{
    nfds_t i;
    for (i = 0; i < n; i++) {
        int fd = fds[i].fd;
        if (dev_fd(&fd)) return 1;
    }
    return 0;
}

/* The model knows the device's own descriptor: aliases are shown as it. */
static int fake_poll(struct pollfd *fds, nfds_t n, int timeout)
{
    int saved[64], r;
    nfds_t i;
    for (i = 0; i < n && i < 64; i++) {
        saved[i] = fds[i].fd;
        dev_fd(&fds[i].fd);
    }
    r = fakedev_poll(fds, n, timeout);
    for (i = 0; i < n && i < 64; i++) fds[i].fd = saved[i];
    return r;
}

EXPORT int poll(struct pollfd *fds, nfds_t n, int timeout)
{
    if (ready_fd() && has_fake(fds, n)) return fake_poll(fds, n, timeout);
    return real_poll(fds, n, timeout);
}

EXPORT int __poll_chk(struct pollfd *fds, nfds_t n, int timeout, size_t fdslen)
{
    if (ready_fd() && has_fake(fds, n)) return fake_poll(fds, n, timeout);
    return real_poll_chk ? real_poll_chk(fds, n, timeout, fdslen) : real_poll(fds, n, timeout);
}
