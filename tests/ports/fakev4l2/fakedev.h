/* A fake V4L2 capture device in user space: the driver model behind
 * tests/ports/fakev4l2/fakev4l2.c (an LD_PRELOAD shim configured by environment
 * variables) and tests/ports/test_v4l2.c (CMocka, system calls wrapped with
 * -Wl,--wrap). It behaves like a strict vb2 driver:
 *
 *  - S_FMT adjusts: unknown pixel formats are replaced by the first offered
 *    one; sizes are clamped to the native size and rounded down to a step;
 *    bytesperline = row bytes + pad, rounded up to `align`; sizeimage has
 *    `extra` bytes past the frame. Padding and slack hold the marker byte
 *    FAKEDEV_MARKER, so a reader that ignores the stride sees garbage.
 *  - REQBUFS grants at most max_buffers; buffers are memfd pages mapped with
 *    mmap(MAP_SHARED) at the offsets QUERYBUF gives; the fd is an eventfd,
 *    readable when a frame is ready, so poll/select/epoll work.
 *  - It refuses what vb2 refuses (EINVAL, EBUSY) and counts what a careful
 *    client must do (STREAMOFF before close, every mapping unmapped).
 *  - Faults: "op:N=ACTION" entries, comma separated; N is the 1-based call
 *    of that op, "N+" means that call and every later one. ops: open,
 *    querycap, enum_fmt, g_fmt, s_fmt, reqbufs, querybuf, qbuf, dqbuf,
 *    streamon, streamoff, mmap, poll. ACTION: an errno name (EINTR, EAGAIN,
 *    EIO, ENODEV, EINVAL, EBUSY, ENOMEM, ENOTTY, ENOENT, EACCES) — ENODEV
 *    unplugs the device for good, EIO puts the queue in its error state —
 *    or, for dqbuf, error (V4L2_BUF_FLAG_ERROR), short (half the
 *    bytesused), zero (bytesused 0), drop (a sequence number skipped),
 *    repeat (the previous frame's sequence number again, as some drivers do).
 *
 * One device, one open at a time, single-threaded. */
#ifndef FAKEDEV_H
#define FAKEDEV_H

#include <poll.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#define FAKEDEV_MAX_FORMATS 64
#define FAKEDEV_MAX_BUFFERS 32
#define FAKEDEV_MAX_FAULTS 32
#define FAKEDEV_MARKER 0xA5

enum {
    FD_OP_OPEN,
    FD_OP_QUERYCAP,
    FD_OP_ENUM_FMT,
    FD_OP_G_FMT,
    FD_OP_S_FMT,
    FD_OP_REQBUFS,
    FD_OP_QUERYBUF,
    FD_OP_QBUF,
    FD_OP_DQBUF,
    FD_OP_STREAMON,
    FD_OP_STREAMOFF,
    FD_OP_MMAP,
    FD_OP_POLL,
    FD_OP_N
};

enum { FA_ERRNO = 1, FA_FLAG_ERROR, FA_SHORT, FA_ZERO, FA_DROP, FA_REPEAT };

typedef struct {
    int op, nth, repeat, action, err;
} fakedev_fault;

typedef struct {
    char path[256];            /* the one path intercepted */
    int mplane;                /* 1: a multi-planar capture device */
    int no_capture;            /* 1: a video output device */
    int no_streaming;          /* 1: no V4L2_CAP_STREAMING */
    int enum_fmt_enotty;       /* 1: ENUM_FMT unsupported */
    uint32_t formats[FAKEDEV_MAX_FORMATS];
    int n_formats;             /* formats offered; may include ones it cannot render (MJPG) */
    int native_w, native_h;    /* the sensor: the largest size */
    int step_w, step_h;        /* sizes round down to these */
    int pad, align, extra;     /* stride and sizeimage slack, see above */
    int max_buffers;
    double fps;                /* 0: a frame whenever a buffer is queued; else frame k is
                                  captured at k/fps after STREAMON and dropped when no
                                  buffer is queued for it */
    const uint16_t *image;     /* native_w × native_h samples of image_bits; NULL: pattern */
    int image_bits;
    uint32_t seq_start;        /* the first sequence number after STREAMON (wrap-around tests) */
    fakedev_fault faults[FAKEDEV_MAX_FAULTS];
    int n_faults;
    int log;                   /* 1: every call on stderr */
} fakedev_config;

/* The real functions the model itself needs (the hosts wrap these names). */
typedef struct {
    int (*close)(int fd);
    void *(*mmap)(void *addr, size_t len, int prot, int flags, int fd, int64_t off);
    int (*munmap)(void *addr, size_t len);
    int (*poll)(struct pollfd *fds, nfds_t n, int timeout);
} fakedev_sys;

typedef struct {
    int open;                  /* 1 while the fd is open */
    int opens, closes;
    int mappings;              /* client mappings alive now */
    int maps, unmaps;
    int closed_streaming;      /* closes while streaming */
    int streaming;
    int lost;
    int buffers;               /* granted by the last REQBUFS */
    int calls[FD_OP_N];
    uint32_t frames;           /* frames handed out by DQBUF (good or not) */
    int violations;            /* EINVAL/EBUSY answers to client mistakes */
} fakedev_report;

void fakedev_defaults(fakedev_config *cfg);
/* 0, or -1 with a message in err. */
int fakedev_parse_faults(fakedev_config *cfg, const char *spec, char *err, size_t errlen);
int fakedev_parse_formats(fakedev_config *cfg, const char *list, char *err, size_t errlen);
int fakedev_format_known(uint32_t fourcc); /* 1 when the model can render it */

/* Resets the model (closing nothing the client still has: call between tests
 * after the client cleaned up). cfg is copied. */
void fakedev_init(const fakedev_config *cfg, const fakedev_sys *sys);

int fakedev_is_path(const char *path);
int fakedev_is_fd(int fd);
int fakedev_is_mapping(const void *addr);

int fakedev_open(const char *path, int flags);
int fakedev_close(int fd);
int fakedev_ioctl(int fd, unsigned long req, void *arg);
/* Offsets are int64_t: the hosts may be built with another off_t. */
void *fakedev_mmap(void *addr, size_t len, int prot, int flags, int fd, int64_t off);
int fakedev_munmap(void *addr, size_t len);
/* For a pollfd array that contains the fake fd (others are polled for real). */
int fakedev_poll(struct pollfd *fds, nfds_t n, int timeout);

void fakedev_get_report(fakedev_report *r);
/* 0 when the client left nothing behind; else a one-line complaint in msg. */
int fakedev_leaks(char *msg, size_t cap);

/* The test pattern at (x, y) of frame `seq` as a 16-bit value, and any
 * source value brought to `bits` bits the way the model renders it. */
uint16_t fakedev_pattern(int x, int y, uint32_t seq);
unsigned fakedev_scale(unsigned v, int from_bits, int to_bits);
#endif
