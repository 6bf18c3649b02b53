/* The libcamera port's bookkeeping (ports/capture/libcamera/lc_core.c) against a
 * fake camera, without libcamera: the fake offers formats per stream role
 * and adjusts requests like validate(), hands out FrameBuffers made of
 * memfds (real fds, real mmap; planes at offsets, shared or dup()ed fds),
 * and completes requests from the test or from a thread, as libcamera does
 * from its own.
 *
 * Covers the format table against libcamera's definitions (stated here
 * independently: DRM byte orders, CSI-2 packing), every mapped format
 * converted from a synthetic frame with a padded stride and a plane offset,
 * the stream choice (roles, adjustment, substitution, errors), the plane
 * mapping arithmetic and one mmap per dmabuf, request cycling (re-queue,
 * corrupt/short/dropped frames, held buffers, timeouts, stop/start),
 * completions from another thread, a camera lost while waiting or on
 * re-queue, cancelling, every error path's clean-up, and frames through
 * the core into depth. */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>
#include <cmocka.h>

#include "dhpsf/capture.h"
#include "dhpsf/pixfmt.h"
#include "libcamera/lc_core.h"
#include "testutil.h"

#define FCC DHPSF_FOURCC
#define CSI2P ((((uint64_t)11) << 56) | 1u)

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void sleep_ms(int ms)
{
    struct timespec ts = {ms / 1000, (long)(ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

static lc_format LF(uint32_t fourcc, uint64_t mod)
{
    lc_format f;
    f.fourcc = fourcc;
    f.modifier = mod;
    return f;
}

static int same(lc_format a, lc_format b) { return a.fourcc == b.fourcc && a.modifier == b.modifier; }

/* ------------------------------------------------- counting mmap/munmap */

static int n_mmap, n_munmap, mmap_fail_at;
static size_t mmap_len[256];

static void *count_mmap(void *a, size_t n, int prot, int flags, int fd, off_t off)
{
    if (mmap_fail_at && n_mmap + 1 == mmap_fail_at) {
        errno = ENOMEM;
        return MAP_FAILED;
    }
    if (n_mmap < 256) mmap_len[n_mmap] = n;
    n_mmap++;
    return mmap(a, n, prot, flags, fd, off);
}

static int count_munmap(void *a, size_t n)
{
    n_munmap++;
    return munmap(a, n);
}

static const lc_sys count_sys = {count_mmap, count_munmap};

/* ------------------------------------------------------------ the fake */

#define MAXF 16

typedef struct fake fake;
struct fake {
    /* what the camera offers and how it adjusts */
    lc_format offer[LC_ROLES][MAXF];
    int n_offer[LC_ROLES]; /* -1: no stream of that role */
    int def_w, def_h, max_w, max_h, align_w;
    size_t stride_align, stride_extra;
    int report_stride;     /* 0: validate reports stride 0 */
    size_t bad_stride;     /* nonzero: reports this stride */
    size_t frame_size;     /* nonzero: reports this frame size */
    int max_buffers;
    lc_format force;       /* fourcc != 0: validate substitutes it */
    lc_format refuse;      /* fourcc != 0: validate calls it invalid */
    int validations;
    /* buffers */
    int planes;            /* per FrameBuffer */
    int share_fd, dup_fd;  /* two planes in one memfd; plane 1 through a dup() */
    size_t offset0;        /* of plane 0 in its memfd */
    size_t short_plane;    /* planes this much shorter than a frame */
    int nbuf;
    int fd[LC_MAX_BUFFERS][3];
    size_t fd_size[LC_MAX_BUFFERS][3];
    uint8_t *fd_map[LC_MAX_BUFFERS][3];
    lc_plane_desc desc[LC_MAX_BUFFERS * 3];
    uint8_t *w[LC_MAX_BUFFERS][3]; /* writable view of each plane */
    size_t stride;         /* the stride the camera uses */
    lc_choice choice;
    /* camera state, under FM */
    int pending[256], p_head, p_n;
    int start_err, stop_err, queue_err, queue_err_after;
    int queue_calls, start_calls, stop_calls;
    int destroyed, destroy_in_flight;
    uint32_t seq;
    dhpsf_capture *cap;
    void (*fill)(fake *f, int slot);
    const void *fill_user;
};

static fake F;
static pthread_mutex_t FM = PTHREAD_MUTEX_INITIALIZER; /* the fake camera's own lock */

static void fake_reset(void)
{
    memset(&F, 0, sizeof F);
    F.n_offer[LC_ROLE_RAW] = F.n_offer[LC_ROLE_VIDEO] = -1;
    F.def_w = 64;
    F.def_h = 48;
    F.max_w = 4096;
    F.max_h = 3072;
    F.align_w = 2;
    F.stride_align = 64;
    F.report_stride = 1;
    F.max_buffers = 8;
    F.planes = 1;
    n_mmap = n_munmap = mmap_fail_at = 0;
}

static void offer(int role, lc_format f)
{
    if (F.n_offer[role] < 0) F.n_offer[role] = 0;
    F.offer[role][F.n_offer[role]++] = f;
}

static int fk_formats(void *cam, int role, lc_format *out, int max)
{
    fake *f = cam;
    int i;
    if (f->n_offer[role] < 0) return -1;
    for (i = 0; i < f->n_offer[role] && i < max; i++) out[i] = f->offer[role][i];
    return i;
}

static size_t align_up(size_t v, size_t a) { return a ? (v + a - 1) / a * a : v; }

static int fk_validate(void *cam, int role, lc_stream_cfg *sc)
{
    fake *f = cam;
    const dhpsf_pixfmt_info *pf;
    int st = LC_VALID, w, h;
    (void)role;
    f->validations++;
    if (f->refuse.fourcc && same(sc->format, f->refuse)) return LC_INVALID;
    if (f->force.fourcc && !same(sc->format, f->force)) {
        sc->format = f->force;
        st = LC_ADJUSTED;
    }
    if (sc->width == 0) {
        sc->width = f->def_w;
        sc->height = f->def_h;
    }
    w = sc->width - sc->width % f->align_w;
    h = sc->height;
    if (w > f->max_w) w = f->max_w;
    if (h > f->max_h) h = f->max_h;
    if (w != sc->width || h != sc->height) st = LC_ADJUSTED;
    sc->width = w;
    sc->height = h;
    pf = dhpsf_pixfmt_find(lc_format_to_dhpsf(sc->format, 1));
    if (!pf) { /* a format dhpsf does not read (YUV420, MJPEG): one byte a pixel will do */
        f->stride = align_up((size_t)w, f->stride_align);
        sc->stride = f->stride;
        sc->frame_size = f->stride * (size_t)h;
        return st;
    }
    f->stride = align_up(dhpsf_pixfmt_line_bytes(pf, w), f->stride_align) + f->stride_extra;
    sc->stride = f->bad_stride ? f->bad_stride : f->report_stride ? f->stride : 0;
    if (!f->report_stride) f->stride = dhpsf_pixfmt_line_bytes(pf, w);
    sc->frame_size = f->frame_size ? f->frame_size : dhpsf_pixfmt_frame_bytes(pf, 0, w, h, f->stride);
    if (sc->buffer_count > f->max_buffers) {
        sc->buffer_count = f->max_buffers;
        st = LC_ADJUSTED;
    }
    return st;
}

static const lc_config_ops fk_config = {fk_formats, fk_validate};

static void push_pending(int s)
{
    F.pending[(F.p_head + F.p_n) % 256] = s;
    F.p_n++;
}

static int pop_pending(void)
{
    int s = -1;
    pthread_mutex_lock(&FM);
    if (F.p_n > 0) {
        s = F.pending[F.p_head];
        F.p_head = (F.p_head + 1) % 256;
        F.p_n--;
    }
    pthread_mutex_unlock(&FM);
    return s;
}

static int n_pending(void)
{
    int n;
    pthread_mutex_lock(&FM);
    n = F.p_n;
    pthread_mutex_unlock(&FM);
    return n;
}

static int fk_start(void *cam)
{
    fake *f = cam;
    f->start_calls++;
    return f->start_err;
}

static int fk_queue(void *cam, int slot)
{
    fake *f = cam;
    int r = 0;
    pthread_mutex_lock(&FM);
    f->queue_calls++;
    if (f->queue_err && f->queue_calls > f->queue_err_after) r = f->queue_err;
    else push_pending(slot);
    pthread_mutex_unlock(&FM);
    return r;
}

/* Like Camera::stop(): every queued request completes, cancelled, before
 * it returns; a camera that is gone refuses and keeps them. */
static int fk_stop(void *cam)
{
    fake *f = cam;
    int s;
    f->stop_calls++;
    if (f->stop_err) return f->stop_err;
    while ((s = pop_pending()) >= 0) lc_cap_complete(f->cap, s, LC_DONE_CANCELLED, 0, 0, NULL, 0);
    return 0;
}

static void fk_destroy(void *cam, int in_flight)
{
    fake *f = cam;
    f->destroyed++;
    f->destroy_in_flight = in_flight;
}

static const lc_camera_ops fk_ops = {fk_start, fk_queue, fk_stop, fk_destroy};

static int memfd(size_t size)
{
    int fd = memfd_create("lc_unit", MFD_CLOEXEC);
    assert_true(fd >= 0);
    assert_int_equal(ftruncate(fd, (off_t)size), 0);
    return fd;
}

static uint8_t *map_rw(int fd, size_t size)
{
    void *m = mmap(NULL, size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    assert_true(m != MAP_FAILED);
    return m;
}

/* FrameBuffers as libcamera's allocator would give them for the choice. */
static void fake_alloc(void)
{
    const lc_choice *ch = &F.choice;
    const uint32_t dh = lc_format_to_dhpsf(ch->stream.format, F.planes);
    const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(dh ? dh : lc_format_to_dhpsf(ch->stream.format, 1));
    size_t len[3] = {0, 0, 0};
    int b, p;
    assert_non_null(pf);
    F.nbuf = ch->stream.buffer_count;
    for (p = 0; p < F.planes; p++) {
        /* a plane count the format does not have still gets sizes */
        const int pp = pf->mem_planes > p ? p : 0;
        len[p] = dhpsf_pixfmt_frame_bytes(pf, pp, ch->stream.width, ch->stream.height, F.stride) - F.short_plane;
    }
    for (b = 0; b < F.nbuf; b++) {
        if (F.share_fd) {
            const size_t off1 = align_up(F.offset0 + len[0], 64) + 64, size = off1 + len[1] + 100;
            F.fd[b][0] = memfd(size);
            F.fd_size[b][0] = size;
            F.fd_map[b][0] = map_rw(F.fd[b][0], size);
            F.desc[b * F.planes + 0] = (lc_plane_desc){F.fd[b][0], F.offset0, len[0]};
            F.desc[b * F.planes + 1] = (lc_plane_desc){F.dup_fd ? dup(F.fd[b][0]) : F.fd[b][0], off1, len[1]};
            if (F.dup_fd) F.fd[b][1] = F.desc[b * F.planes + 1].fd;
            F.w[b][0] = F.fd_map[b][0] + F.offset0;
            F.w[b][1] = F.fd_map[b][0] + off1;
        } else {
            for (p = 0; p < F.planes; p++) {
                const size_t off = p == 0 ? F.offset0 : 0, size = off + len[p] + 100;
                F.fd[b][p] = memfd(size);
                F.fd_size[b][p] = size;
                F.fd_map[b][p] = map_rw(F.fd[b][p], size);
                F.desc[b * F.planes + p] = (lc_plane_desc){F.fd[b][p], off, len[p]};
                F.w[b][p] = F.fd_map[b][p] + off;
            }
        }
    }
}

static void fake_free(void)
{
    int b, p;
    for (b = 0; b < F.nbuf; b++)
        for (p = 0; p < 3; p++) {
            if (F.fd_map[b][p]) munmap(F.fd_map[b][p], F.fd_size[b][p]);
            if (F.fd[b][p] > 0) close(F.fd[b][p]);
        }
    F.nbuf = 0;
}

static dhpsf_capture_config cfg_of(const uint32_t *formats, int n, int w, int h, int buffers)
{
    dhpsf_capture_config c;
    memset(&c, 0, sizeof c);
    c.formats = formats;
    c.n_formats = n;
    c.width = w;
    c.height = h;
    c.buffers = buffers;
    return c;
}

/* What the glue does: choose, allocate, build the handle. */
static dhpsf_err fake_open(const dhpsf_capture_config *cfg, dhpsf_capture **cap, char *err, size_t errlen)
{
    lc_setup s;
    dhpsf_err e = lc_choose(&fk_config, &F, cfg, &F.choice, err, errlen);
    *cap = NULL;
    if (e) return e;
    fake_alloc();
    memset(&s, 0, sizeof s);
    s.choice = &F.choice;
    s.buffers = F.nbuf;
    s.planes = F.planes;
    s.plane = F.desc;
    s.ops = &fk_ops;
    s.cam = &F;
    s.sys = &count_sys;
    s.cancel = cfg ? cfg->cancel : NULL;
    s.card = "fake sensor";
    s.bus = "/base/fake@10";
    s.name = "/base/fake@10";
    e = lc_cap_create(cap, &s, err, errlen);
    F.cap = *cap;
    return e;
}

static dhpsf_capture *open_ok(const dhpsf_capture_config *cfg)
{
    char err[LC_ERRLEN];
    dhpsf_capture *cap;
    dhpsf_err e = fake_open(cfg, &cap, err, sizeof err);
    if (e) fail_msg("open: %s (%s)", dhpsf_strerror(e), err);
    return cap;
}

/* Completes the oldest queued request; bytes used = the planes' lengths
 * unless `used` says otherwise. Returns the slot, -1 when none is queued. */
static int deliver(int status, uint32_t seq, const size_t *used)
{
    size_t u[3];
    int s = pop_pending(), p;
    if (s < 0) return -1;
    for (p = 0; p < F.planes; p++) u[p] = used ? used[p] : F.desc[s * F.planes + p].length;
    if (F.fill) F.fill(&F, s);
    lc_cap_complete(F.cap, s, status, seq, (uint64_t)now_ns(), u, F.planes);
    return s;
}

static void close_clean(dhpsf_capture *cap)
{
    dhpsf_capture_close(cap);
    assert_int_equal(F.destroyed, 1);
    assert_int_equal(n_mmap, n_munmap);
    fake_free();
}

/* --------------------------------------------- libcamera's format definitions */

enum { K_MONO, K_YUYV, K_UYVY, K_NV12, K_NV21, K_RGB888, K_BGR888, K_BAYER };

typedef struct {
    const char *name; /* libcamera::formats:: */
    lc_format lc;
    int planes;       /* of its FrameBuffers */
    uint32_t expect;  /* the core's format */
    int kind, bits, packing; /* packing: 8, 16 (LE container), 10 / 12 (CSI-2 packed) */
    const char *cfa;  /* Bayer: colours of (0,0) (1,0) (0,1) (1,1) */
} tfmt;

/* From DRM's drm_fourcc.h and libcamera's formats.yaml, written out here
 * again so that the test does not take lc_core.h's word for them. */
static const tfmt T[] = {
    {"R8", {FCC('R', '8', ' ', ' '), 0}, 1, DHPSF_PIX_GREY, K_MONO, 8, 8, NULL},
    {"R10", {FCC('R', '1', '0', ' '), 0}, 1, DHPSF_PIX_Y10, K_MONO, 10, 16, NULL},
    {"R12", {FCC('R', '1', '2', ' '), 0}, 1, DHPSF_PIX_Y12, K_MONO, 12, 16, NULL},
    {"R16", {FCC('R', '1', '6', ' '), 0}, 1, DHPSF_PIX_Y16, K_MONO, 16, 16, NULL},
    {"R10_CSI2P", {FCC('R', '1', '0', ' '), CSI2P}, 1, DHPSF_PIX_Y10P, K_MONO, 10, 10, NULL},
    {"R12_CSI2P", {FCC('R', '1', '2', ' '), CSI2P}, 1, DHPSF_PIX_Y12P, K_MONO, 12, 12, NULL},
    {"YUYV", {FCC('Y', 'U', 'Y', 'V'), 0}, 1, DHPSF_PIX_YUYV, K_YUYV, 8, 8, NULL},
    {"UYVY", {FCC('U', 'Y', 'V', 'Y'), 0}, 1, DHPSF_PIX_UYVY, K_UYVY, 8, 8, NULL},
    {"NV12", {FCC('N', 'V', '1', '2'), 0}, 1, DHPSF_PIX_NV12, K_NV12, 8, 8, NULL},
    {"NV21", {FCC('N', 'V', '2', '1'), 0}, 1, DHPSF_PIX_NV21, K_NV21, 8, 8, NULL},
    {"NV12", {FCC('N', 'V', '1', '2'), 0}, 2, DHPSF_PIX_NV12M, K_NV12, 8, 8, NULL},
    {"NV21", {FCC('N', 'V', '2', '1'), 0}, 2, DHPSF_PIX_NV21M, K_NV21, 8, 8, NULL},
    /* DRM RGB888: [23:0] R:G:B little endian = bytes B, G, R */
    {"RGB888", {FCC('R', 'G', '2', '4'), 0}, 1, DHPSF_PIX_BGR24, K_RGB888, 8, 8, NULL},
    {"BGR888", {FCC('B', 'G', '2', '4'), 0}, 1, DHPSF_PIX_RGB24, K_BGR888, 8, 8, NULL},
    {"SRGGB8", {FCC('R', 'G', 'G', 'B'), 0}, 1, DHPSF_PIX_SRGGB8, K_BAYER, 8, 8, "RGGB"},
    {"SGRBG8", {FCC('G', 'R', 'B', 'G'), 0}, 1, DHPSF_PIX_SGRBG8, K_BAYER, 8, 8, "GRBG"},
    {"SGBRG8", {FCC('G', 'B', 'R', 'G'), 0}, 1, DHPSF_PIX_SGBRG8, K_BAYER, 8, 8, "GBRG"},
    {"SBGGR8", {FCC('B', 'A', '8', '1'), 0}, 1, DHPSF_PIX_SBGGR8, K_BAYER, 8, 8, "BGGR"},
    {"SRGGB10", {FCC('R', 'G', '1', '0'), 0}, 1, DHPSF_PIX_SRGGB10, K_BAYER, 10, 16, "RGGB"},
    {"SGRBG10", {FCC('B', 'A', '1', '0'), 0}, 1, DHPSF_PIX_SGRBG10, K_BAYER, 10, 16, "GRBG"},
    {"SGBRG10", {FCC('G', 'B', '1', '0'), 0}, 1, DHPSF_PIX_SGBRG10, K_BAYER, 10, 16, "GBRG"},
    {"SBGGR10", {FCC('B', 'G', '1', '0'), 0}, 1, DHPSF_PIX_SBGGR10, K_BAYER, 10, 16, "BGGR"},
    {"SRGGB12", {FCC('R', 'G', '1', '2'), 0}, 1, DHPSF_PIX_SRGGB12, K_BAYER, 12, 16, "RGGB"},
    {"SGRBG12", {FCC('B', 'A', '1', '2'), 0}, 1, DHPSF_PIX_SGRBG12, K_BAYER, 12, 16, "GRBG"},
    {"SGBRG12", {FCC('G', 'B', '1', '2'), 0}, 1, DHPSF_PIX_SGBRG12, K_BAYER, 12, 16, "GBRG"},
    {"SBGGR12", {FCC('B', 'G', '1', '2'), 0}, 1, DHPSF_PIX_SBGGR12, K_BAYER, 12, 16, "BGGR"},
    {"SRGGB16", {FCC('R', 'G', 'B', '6'), 0}, 1, DHPSF_PIX_SRGGB16, K_BAYER, 16, 16, "RGGB"},
    {"SGRBG16", {FCC('G', 'R', '1', '6'), 0}, 1, DHPSF_PIX_SGRBG16, K_BAYER, 16, 16, "GRBG"},
    {"SGBRG16", {FCC('G', 'B', '1', '6'), 0}, 1, DHPSF_PIX_SGBRG16, K_BAYER, 16, 16, "GBRG"},
    {"SBGGR16", {FCC('B', 'Y', 'R', '2'), 0}, 1, DHPSF_PIX_SBGGR16, K_BAYER, 16, 16, "BGGR"},
    {"SRGGB10_CSI2P", {FCC('R', 'G', '1', '0'), CSI2P}, 1, DHPSF_PIX_SRGGB10P, K_BAYER, 10, 10, "RGGB"},
    {"SGRBG10_CSI2P", {FCC('B', 'A', '1', '0'), CSI2P}, 1, DHPSF_PIX_SGRBG10P, K_BAYER, 10, 10, "GRBG"},
    {"SGBRG10_CSI2P", {FCC('G', 'B', '1', '0'), CSI2P}, 1, DHPSF_PIX_SGBRG10P, K_BAYER, 10, 10, "GBRG"},
    {"SBGGR10_CSI2P", {FCC('B', 'G', '1', '0'), CSI2P}, 1, DHPSF_PIX_SBGGR10P, K_BAYER, 10, 10, "BGGR"},
    {"SRGGB12_CSI2P", {FCC('R', 'G', '1', '2'), CSI2P}, 1, DHPSF_PIX_SRGGB12P, K_BAYER, 12, 12, "RGGB"},
    {"SGRBG12_CSI2P", {FCC('B', 'A', '1', '2'), CSI2P}, 1, DHPSF_PIX_SGRBG12P, K_BAYER, 12, 12, "GRBG"},
    {"SGBRG12_CSI2P", {FCC('G', 'B', '1', '2'), CSI2P}, 1, DHPSF_PIX_SGBRG12P, K_BAYER, 12, 12, "GBRG"},
    {"SBGGR12_CSI2P", {FCC('B', 'G', '1', '2'), CSI2P}, 1, DHPSF_PIX_SBGGR12P, K_BAYER, 12, 12, "BGGR"},
};
#define NT ((int)(sizeof T / sizeof T[0]))

/* One sample into a row, by the packing's definition. CSI-2 10-bit: 4
 * pixels in 5 bytes, the high 8 bits each, then the 2-bit remainders with
 * pixel 0 lowest; 12-bit: 2 pixels in 3 bytes likewise with 4-bit ones. */
static void put_sample(uint8_t *row, int x, unsigned v, int packing)
{
    switch (packing) {
    case 8: row[x] = (uint8_t)v; break;
    case 16:
        row[2 * x] = (uint8_t)(v & 255u);
        row[2 * x + 1] = (uint8_t)(v >> 8);
        break;
    case 10:
        row[5 * (x / 4) + x % 4] = (uint8_t)(v >> 2);
        row[5 * (x / 4) + 4] |= (uint8_t)((v & 3u) << (2 * (x % 4)));
        break;
    case 12:
        row[3 * (x / 2) + x % 2] = (uint8_t)(v >> 4);
        row[3 * (x / 2) + 2] |= (uint8_t)((v & 15u) << (4 * (x % 2)));
        break;
    default: fail();
    }
}

static unsigned mono_val(int x, int y, int bits) { return (unsigned)(x * 37 + y * 101 + (x * y) % 13) % (1u << bits); }
static unsigned luma(int x, int y) { return (unsigned)(x * 5 + y * 11 + 3) & 255u; }
static unsigned red(int x, int y) { return (unsigned)(x * 3 + y * 7) & 255u; }
static unsigned green(int x, int y) { return (unsigned)(x * 11 + y * 2 + 50) & 255u; }
static unsigned blue(int x, int y) { return (unsigned)(x + y * 13 + 100) & 255u; }
/* Bayer: a constant per colour, every bit of a 10/12-bit remainder used */
static unsigned bayer_val(char colour, int bits)
{
    const unsigned v16 = colour == 'R' ? 0x56C3u : colour == 'G' ? 0xA95Au : 0xF1FDu;
    return v16 >> (16 - bits);
}

static const tfmt *fill_fmt;

/* Writes a frame of fill_fmt into slot's planes (padding left as garbage). */
static void fill_frame(fake *f, int slot)
{
    const tfmt *t = fill_fmt;
    const int W = f->choice.stream.width, H = f->choice.stream.height;
    int x, y;
    for (y = 0; y < H; y++) {
        uint8_t *row = f->w[slot][0] + (size_t)y * f->stride;
        memset(row, 0, dhpsf_pixfmt_line_bytes(dhpsf_pixfmt_find(t->expect), W));
        for (x = 0; x < W; x++) {
            switch (t->kind) {
            case K_MONO: put_sample(row, x, mono_val(x, y, t->bits), t->packing); break;
            case K_YUYV:
                row[2 * x] = (uint8_t)luma(x, y);
                row[4 * (x / 2) + 1 + 2 * (x % 2)] = (uint8_t)(x % 2 ? 90 : 160); /* U, V */
                break;
            case K_UYVY:
                row[2 * x + 1] = (uint8_t)luma(x, y);
                row[4 * (x / 2) + 2 * (x % 2)] = (uint8_t)(x % 2 ? 90 : 160);
                break;
            case K_NV12:
            case K_NV21: row[x] = (uint8_t)luma(x, y); break;
            case K_RGB888:
                row[3 * x] = (uint8_t)blue(x, y);
                row[3 * x + 1] = (uint8_t)green(x, y);
                row[3 * x + 2] = (uint8_t)red(x, y);
                break;
            case K_BGR888:
                row[3 * x] = (uint8_t)red(x, y);
                row[3 * x + 1] = (uint8_t)green(x, y);
                row[3 * x + 2] = (uint8_t)blue(x, y);
                break;
            case K_BAYER: put_sample(row, x, bayer_val(t->cfa[(y & 1) * 2 + (x & 1)], t->bits), t->packing); break;
            }
        }
    }
    if (t->kind == K_NV12 || t->kind == K_NV21) {
        /* CbCr after Y in one plane, or in plane 1 */
        uint8_t *c = f->planes == 2 ? f->w[slot][1] : f->w[slot][0] + (size_t)H * f->stride;
        for (y = 0; y < (H + 1) / 2; y++) memset(c + (size_t)y * f->stride, 77, (size_t)W);
    }
}

static float expect_plane(const tfmt *t, int c, int planes, int x, int y)
{
    switch (t->kind) {
    case K_MONO: return (float)mono_val(x, y, t->bits);
    case K_YUYV:
    case K_UYVY:
    case K_NV12:
    case K_NV21: return (float)luma(x, y);
    case K_RGB888:
    case K_BGR888:
        if (planes == 1) return (float)green(x, y);
        return (float)(c == 0 ? red(x, y) : c == 1 ? green(x, y) : blue(x, y));
    default: return (float)bayer_val(planes == 1 ? 'G' : "RGB"[c], t->bits);
    }
}

/* -------------------------------------------------------------- formats */

static void test_format_table(void **state)
{
    static const lc_format unknown[] = {
        {FCC('X', 'R', '2', '4'), 0},                     /* XRGB8888 */
        {FCC('M', 'J', 'P', 'G'), 0},                     /* MJPEG */
        {FCC('Y', 'U', '1', '2'), 0},                     /* YUV420, 3 planes */
        {FCC('R', 'G', '1', '0'), (((uint64_t)1) << 56) | 13}, /* SRGGB10_IPU3 */
        {FCC('R', 'G', '1', '0'), (((uint64_t)11) << 56) | 2}, /* an unknown MIPI modifier */
        {FCC('R', '8', ' ', ' '), CSI2P},                 /* no such thing */
    };
    char name[40];
    int i;
    (void)state;
    for (i = 0; i < NT; i++) {
        lc_format back;
        const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(T[i].expect);
        assert_non_null(pf);
        if (lc_format_to_dhpsf(T[i].lc, T[i].planes) != T[i].expect) fail_msg("%s/%d", T[i].name, T[i].planes);
        assert_int_equal(lc_format_from_dhpsf(T[i].expect, &back), 1);
        assert_true(same(back, T[i].lc));
        assert_string_equal(lc_format_name(T[i].lc, name, sizeof name), T[i].name);
        assert_int_equal(pf->mem_planes, T[i].planes);
        assert_int_equal(pf->bits, T[i].bits);
        assert_int_equal(lc_format_is_raw(T[i].expect), T[i].kind == K_MONO || T[i].kind == K_BAYER);
        /* three buffers planes: nothing the core knows */
        assert_int_equal(lc_format_to_dhpsf(T[i].lc, 3), 0);
    }
    /* a one-plane format split in two planes is not something to read */
    assert_int_equal(lc_format_to_dhpsf(LF(FCC('Y', 'U', 'Y', 'V'), 0), 2), 0);
    for (i = 0; i < (int)(sizeof unknown / sizeof unknown[0]); i++)
        assert_int_equal(lc_format_to_dhpsf(unknown[i], 1), 0);
    assert_string_equal(lc_format_name(unknown[0], name, sizeof name), "XR24");
    assert_string_equal(lc_format_name(unknown[3], name, sizeof name), "RG10/0x10000000000000d");
    /* every format the core converts that libcamera can deliver is mapped */
    for (i = 0; dhpsf_pixfmt_at(i); i++) {
        lc_format f;
        const uint32_t fcc = dhpsf_pixfmt_at(i)->fourcc;
        if (!lc_format_from_dhpsf(fcc, &f)) fail_msg("%s has no libcamera format", dhpsf_pixfmt_at(i)->name);
    }
    assert_int_equal(lc_format_from_dhpsf(FCC('X', 'X', 'X', 'X'), NULL), 0);
}

/* Every format: one synthetic frame through the port, with a padded
 * stride and plane 0 at an offset in its dmabuf, converted by the core. */
static void convert_case(const tfmt *t, int share, int dup_fd)
{
    enum { W = 66, H = 10 };
    static float out[3][W * H];
    float *o[3] = {out[0], out[1], out[2]};
    dhpsf_capture_config cfg = cfg_of(&t->expect, 1, W, H, 4);
    const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(t->expect);
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    dhpsf_pixfmt_image img;
    const dhpsf_capture_info *info;
    int planes, x, y, c;
    fake_reset();
    offer(LC_ROLE_RAW, LF(FCC('X', 'R', '2', '4'), 0));
    offer(lc_format_is_raw(t->expect) ? LC_ROLE_RAW : LC_ROLE_VIDEO, t->lc);
    F.planes = t->planes;
    F.share_fd = share;
    F.dup_fd = dup_fd;
    F.offset0 = 200;
    F.stride_extra = 8; /* stride = 64-aligned line + 8 */
    F.fill = fill_frame;
    fill_fmt = t;
    cap = open_ok(&cfg);
    info = dhpsf_capture_get_info(cap);
    assert_int_equal(info->backend, DHPSF_CAPTURE_LIBCAMERA);
    assert_int_equal(info->fourcc, t->expect);
    assert_int_equal(info->width, W);
    assert_int_equal(info->height, H);
    assert_int_equal(info->mem_planes, t->planes);
    assert_int_equal(info->stride[0], F.stride);
    assert_true(F.stride > dhpsf_pixfmt_line_bytes(pf, W));
    assert_int_equal(info->buffers, 4);
    assert_int_equal(F.choice.role, lc_format_is_raw(t->expect) ? LC_ROLE_RAW : LC_ROLE_VIDEO);
    /* one mapping per dmabuf: 4 buffers of 1 or 2 memfds */
    assert_int_equal(n_mmap, 4 * (share ? 1 : t->planes));
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(n_pending(), 4);
    assert_int_equal(deliver(LC_DONE_OK, 1, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 1000), DHPSF_OK);
    assert_int_equal(f.index, 0);
    assert_int_equal(f.fourcc, t->expect);
    assert_int_equal(f.mem_planes, t->planes);
    assert_int_equal(f.plane[0].stride, F.stride);
    assert_true(f.flags & DHPSF_FRAME_TS_MONOTONIC);
    /* the port's (read-only) view shows what the camera wrote at the offset */
    assert_memory_equal(f.plane[0].data, F.w[0][0], F.desc[0].length);
    if (t->planes == 2) {
        assert_memory_equal(f.plane[1].data, F.w[0][1], F.desc[1].length);
        assert_int_equal(f.plane[1].stride, F.stride);
        if (share) /* one mapping, each plane at its own offset */
            assert_int_equal(f.plane[1].data - f.plane[0].data, (ptrdiff_t)(F.desc[1].offset - F.desc[0].offset));
    }
    assert_int_equal(dhpsf_capture_frame_image(&f, &img), DHPSF_OK);
    for (planes = 1; planes <= pf->max_planes; planes += 2) {
        assert_int_equal(dhpsf_pixfmt_convert_band(&img, planes, 0, H, o, W, NULL), DHPSF_OK);
        for (c = 0; c < planes; c++)
            for (y = 0; y < H; y++)
                for (x = 0; x < W; x++) {
                    const float want = expect_plane(t, c, planes, x, y), got = out[c][y * W + x];
                    if (got != want)
                        fail_msg("%s/%d planes=%d c=%d (%d,%d): %g, want %g", t->name, t->planes, planes, c, x, y,
                                 (double)got, (double)want);
                }
    }
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    assert_int_equal(n_pending(), 4);
    close_clean(cap);
}

static void test_each_format_converts(void **state)
{
    int i;
    (void)state;
    for (i = 0; i < NT; i++) {
        convert_case(&T[i], 0, 0);
        if (T[i].planes == 2) {
            convert_case(&T[i], 1, 0); /* Y and CbCr in one dmabuf */
            convert_case(&T[i], 1, 1); /* ... reached through two fds */
        }
    }
}

/* --------------------------------------------------------------- choice */

static void test_choice_roles_and_adjustment(void **state)
{
    static const uint32_t nv12_first[] = {DHPSF_PIX_NV12, DHPSF_PIX_SRGGB10P};
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg = cfg_of(NULL, 0, 0, 0, 0);
    lc_choice ch;
    char err[LC_ERRLEN], name[40];
    (void)state;
    /* a Raspberry Pi-like sensor: raw Bayer from the raw role, YUV from the ISP */
    fake_reset();
    offer(LC_ROLE_RAW, LF(FCC('R', 'G', '1', '0'), CSI2P));
    offer(LC_ROLE_RAW, LF(FCC('R', 'G', '1', '0'), 0));
    offer(LC_ROLE_VIDEO, LF(FCC('Y', 'U', '1', '2'), 0));
    offer(LC_ROLE_VIDEO, LF(FCC('N', 'V', '1', '2'), 0));
    offer(LC_ROLE_VIDEO, LF(FCC('X', 'R', '2', '4'), 0));
    /* the default list: raw Bayer (unpacked 10 before packed 10) from the raw role, default size */
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.role, LC_ROLE_RAW);
    assert_int_equal(ch.fourcc, DHPSF_PIX_SRGGB10);
    assert_int_equal(ch.stream.width, 64);
    assert_int_equal(ch.stream.height, 48);
    assert_int_equal(ch.stream.buffer_count, 4);
    /* offered: the core's names where it has them, DRM's otherwise */
    assert_int_equal(ch.n_offered, 5);
    assert_int_equal(ch.offered[0], DHPSF_PIX_SRGGB10P);
    assert_int_equal(ch.offered[1], DHPSF_PIX_SRGGB10);
    assert_int_equal(ch.offered[2], FCC('Y', 'U', '1', '2'));
    assert_int_equal(ch.offered[3], DHPSF_PIX_NV12);
    /* the caller's order wins; NV12 comes from the video role; the size is adjusted and honoured */
    cfg = cfg_of(nv12_first, 2, 1001, 701, 12);
    F.align_w = 16;
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.role, LC_ROLE_VIDEO);
    assert_int_equal(ch.fourcc, DHPSF_PIX_NV12);
    assert_int_equal(ch.stream.width, 992);
    assert_int_equal(ch.stream.height, 701);
    assert_int_equal(ch.stream.stride, 1024);
    assert_int_equal(ch.stream.buffer_count, 8); /* the camera's maximum */
    /* a camera that substitutes another format: the next of the list */
    F.force = LF(FCC('Y', 'U', '1', '2'), 0);
    F.validations = 0;
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_FORMAT);
    assert_int_equal(F.validations, 2);
    assert_non_null(strstr(err, "no pixel format dhpsf can use"));
    assert_non_null(strstr(err, "raw: SRGGB10_CSI2P SRGGB10; video: YU12 NV12 XR24"));
    F.force.fourcc = 0;
    F.refuse = LF(FCC('N', 'V', '1', '2'), 0);
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.fourcc, DHPSF_PIX_SRGGB10P);
    assert_int_equal(ch.role, LC_ROLE_RAW);
    assert_string_equal(lc_format_name(ch.stream.format, name, sizeof name), "SRGGB10_CSI2P");
    F.refuse.fourcc = 0;
    /* one format asked that the camera lacks */
    cfg = cfg_of(grey, 1, 0, 0, 0);
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_FORMAT);
    assert_non_null(strstr(err, "does not capture GREY"));
    /* a mono sensor whose grey comes only from the video role */
    fake_reset();
    offer(LC_ROLE_VIDEO, LF(FCC('R', '8', ' ', ' '), 0));
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.role, LC_ROLE_VIDEO);
    assert_int_equal(ch.fourcc, DHPSF_PIX_GREY);
    /* a stride not reported: the row length */
    F.report_stride = 0;
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.stream.stride, 64);
}

static void test_choice_errors(void **state)
{
    static const uint32_t bogus[] = {FCC('Z', 'Z', 'Z', 'Z')};
    static const uint32_t grey[] = {DHPSF_PIX_GREY};
    dhpsf_capture_config cfg;
    lc_choice ch;
    char err[LC_ERRLEN];
    (void)state;
    fake_reset();
    offer(LC_ROLE_RAW, LF(FCC('R', '8', ' ', ' '), 0));
    cfg = cfg_of(bogus, 1, 0, 0, 0);
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_FORMAT);
    assert_non_null(strstr(err, "'ZZZZ' is not one dhpsf can convert"));
    cfg = cfg_of(grey, 1, 640, 0, 0); /* half a size */
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_ARG);
    cfg = cfg_of(grey, 0, 0, 0, 0);
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_ARG);
    cfg = cfg_of(grey, 1, 0, 0, 99);
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_ARG);
    assert_int_equal(lc_choose(NULL, &F, NULL, &ch, err, sizeof err), DHPSF_ERR_ARG);
    /* the camera's stride below a row, its frame size below the image */
    cfg = cfg_of(grey, 1, 0, 0, 0);
    F.bad_stride = 63;
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_SIZE);
    assert_non_null(strstr(err, "stride 63 is below one row (64 bytes)"));
    F.bad_stride = 0;
    F.frame_size = 64 * 48 - 1;
    assert_int_equal(lc_choose(&fk_config, &F, &cfg, &ch, err, sizeof err), DHPSF_ERR_SIZE);
    F.frame_size = 0;
    /* NULL cfg: defaults */
    assert_int_equal(lc_choose(&fk_config, &F, NULL, &ch, err, sizeof err), DHPSF_OK);
    assert_int_equal(ch.fourcc, DHPSF_PIX_GREY);
    /* a camera with no stream at all */
    fake_reset();
    assert_int_equal(lc_choose(&fk_config, &F, NULL, &ch, err, sizeof err), DHPSF_ERR_IO);
    assert_non_null(strstr(err, "no stream"));
    /* a camera whose streams offer nothing dhpsf reads */
    offer(LC_ROLE_VIDEO, LF(FCC('M', 'J', 'P', 'G'), 0));
    offer(LC_ROLE_RAW, LF(FCC('R', 'G', '1', '0'), (((uint64_t)1) << 56) | 13));
    assert_int_equal(lc_choose(&fk_config, &F, NULL, &ch, err, sizeof err), DHPSF_ERR_FORMAT);
    assert_non_null(strstr(err, "raw: RG10/0x10000000000000d; video: MJPG"));
    assert_int_equal(F.validations, 0);
}

/* -------------------------------------------------------------- mapping */

static void test_plan_arithmetic(void **state)
{
    lc_plane_desc d[6];
    lc_buf_id id[6];
    lc_map_plan m[6];
    int which[6];
    (void)state;
    memset(id, 0, sizeof id);
    /* NV12 in one dmabuf, CbCr listed first and at the higher offset */
    d[0] = (lc_plane_desc){5, 4096, 2048};
    d[1] = (lc_plane_desc){5, 0, 4096};
    id[0] = (lc_buf_id){1, 77, 5};
    id[1] = (lc_buf_id){1, 77, 5};
    assert_int_equal(lc_plan_maps(d, id, 2, m, which), 1);
    assert_int_equal(m[0].length, 6144);
    assert_int_equal(m[0].fd, 5);
    assert_int_equal(which[0], 0);
    assert_int_equal(which[1], 0);
    /* two fds of one dmabuf (same inode): one mapping, the longer extent */
    d[1].fd = 9;
    id[1].fd = 9;
    assert_int_equal(lc_plan_maps(d, id, 2, m, which), 1);
    assert_int_equal(m[0].length, 6144);
    /* fstat failed on both: the fd numbers decide */
    memset(id, 0, sizeof id);
    id[0].fd = 5;
    id[1].fd = 9;
    assert_int_equal(lc_plan_maps(d, id, 2, m, which), 2);
    assert_int_equal(m[0].length, 6144);
    assert_int_equal(m[1].length, 4096);
    assert_int_equal(which[1], 1);
    /* buffers carved out of one big dmabuf: one mapping over all */
    d[0] = (lc_plane_desc){3, 0, 1000};
    d[1] = (lc_plane_desc){3, 3000, 1000};
    d[2] = (lc_plane_desc){3, 1000, 1000};
    d[3] = (lc_plane_desc){4, 8, 10};
    for (int i = 0; i < 4; i++) id[i] = (lc_buf_id){1, d[i].fd == 3 ? 10u : 11u, d[i].fd};
    assert_int_equal(lc_plan_maps(d, id, 4, m, which), 2);
    assert_int_equal(m[0].length, 4000);
    assert_int_equal(m[1].length, 18);
    assert_int_equal(which[2], 0);
    assert_int_equal(which[3], 1);
    /* invalid planes */
    d[0] = (lc_plane_desc){3, (size_t)-10, 100};
    assert_int_equal(lc_plan_maps(d, id, 1, m, which), DHPSF_ERR_SIZE);
    d[0] = (lc_plane_desc){3, 0xffffffffu, 100};
    assert_int_equal(lc_plan_maps(d, id, 1, m, which), DHPSF_ERR_ARG);
    d[0] = (lc_plane_desc){3, 0, 0};
    assert_int_equal(lc_plan_maps(d, id, 1, m, which), DHPSF_ERR_ARG);
    d[0] = (lc_plane_desc){-1, 0, 10};
    assert_int_equal(lc_plan_maps(d, id, 1, m, which), DHPSF_ERR_ARG);
    assert_int_equal(lc_plan_maps(d, id, 0, m, which), 0);
}

static void test_setup_errors_leave_nothing(void **state)
{
    static const uint32_t yuyv[] = {DHPSF_PIX_YUYV};
    static const uint32_t nv12[] = {DHPSF_PIX_NV12};
    dhpsf_capture_config cfg = cfg_of(yuyv, 1, 0, 0, 0);
    dhpsf_capture *cap;
    lc_setup s;
    char err[LC_ERRLEN];
    (void)state;
    /* a plane one byte shorter than the frame */
    fake_reset();
    offer(LC_ROLE_VIDEO, LF(FCC('Y', 'U', 'Y', 'V'), 0));
    F.short_plane = 1;
    assert_int_equal(fake_open(&cfg, &cap, err, sizeof err), DHPSF_ERR_SIZE);
    assert_null(cap);
    assert_non_null(strstr(err, "buffer 0 plane 0 holds"));
    assert_int_equal(n_mmap, 0);
    assert_int_equal(F.destroyed, 0); /* the caller still owns its camera */
    fake_free();
    /* YUYV in two planes */
    fake_reset();
    offer(LC_ROLE_VIDEO, LF(FCC('Y', 'U', 'Y', 'V'), 0));
    F.planes = 2;
    assert_int_equal(fake_open(&cfg, &cap, err, sizeof err), DHPSF_ERR_FORMAT);
    assert_non_null(strstr(err, "YUYV buffers come in 2 planes"));
    fake_free();
    /* the third mmap fails: the two before are undone */
    fake_reset();
    offer(LC_ROLE_VIDEO, LF(FCC('N', 'V', '1', '2'), 0));
    cfg = cfg_of(nv12, 1, 0, 0, 0);
    F.planes = 2;
    mmap_fail_at = 3;
    assert_int_equal(fake_open(&cfg, &cap, err, sizeof err), DHPSF_ERR_IO);
    assert_non_null(strstr(err, "mmap"));
    assert_int_equal(n_mmap, 2);
    assert_int_equal(n_munmap, 2);
    fake_free();
    /* bad setups */
    assert_int_equal(lc_cap_create(&cap, NULL, err, sizeof err), DHPSF_ERR_ARG);
    memset(&s, 0, sizeof s);
    s.choice = &F.choice;
    s.ops = &fk_ops;
    s.plane = F.desc;
    s.buffers = 1;
    s.planes = 1;
    assert_int_equal(lc_cap_create(&cap, &s, err, sizeof err), DHPSF_ERR_ARG);
    s.buffers = LC_MAX_BUFFERS + 1;
    assert_int_equal(lc_cap_create(&cap, &s, err, sizeof err), DHPSF_ERR_ARG);
    s.buffers = 4;
    s.planes = 4;
    assert_int_equal(lc_cap_create(&cap, &s, err, sizeof err), DHPSF_ERR_ARG);
}

/* -------------------------------------------------------------- cycling */

static const uint32_t r8[] = {DHPSF_PIX_GREY};

static dhpsf_capture *grey_camera(int buffers)
{
    dhpsf_capture_config cfg = cfg_of(r8, 1, 0, 0, buffers);
    fake_reset();
    offer(LC_ROLE_RAW, LF(FCC('R', '8', ' ', ' '), 0));
    return open_ok(&cfg);
}

static void test_request_cycling(void **state)
{
    dhpsf_capture_frame f[4], g;
    const dhpsf_capture_stats *st;
    dhpsf_capture *cap = grey_camera(4);
    size_t short_used[1] = {64 * 48 - 1};
    int i;
    (void)state;
    st = dhpsf_capture_get_stats(cap);
    assert_int_equal(dhpsf_capture_next(cap, &g, 10), DHPSF_ERR_STATE); /* not started */
    assert_non_null(strstr(dhpsf_capture_error(cap), "not streaming"));
    assert_int_equal(n_pending(), 0);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK); /* again: nothing more queued */
    assert_int_equal(F.start_calls, 1);
    assert_int_equal(n_pending(), 4);
    assert_int_equal(lc_cap_in_flight(cap), 4);
    /* frames in completion order, the buffer ids the requests' */
    for (i = 0; i < 4; i++) assert_int_equal(deliver(LC_DONE_OK, (uint32_t)(10 + i), NULL), i);
    for (i = 0; i < 4; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f[i], 100), DHPSF_OK);
        assert_int_equal(f[i].index, i);
        assert_int_equal(f[i].sequence, 10 + i);
    }
    /* every buffer held: an error, not a hang */
    assert_int_equal(dhpsf_capture_next(cap, &g, -1), DHPSF_ERR_STATE);
    assert_non_null(strstr(dhpsf_capture_error(cap), "release frames first"));
    /* release re-queues, in the caller's order */
    assert_int_equal(dhpsf_capture_release(cap, &f[2]), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f[0]), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f[0]), DHPSF_ERR_ARG); /* twice */
    g = f[0];
    g.index = 7;
    assert_int_equal(dhpsf_capture_release(cap, &g), DHPSF_ERR_ARG);
    assert_int_equal(n_pending(), 2);
    assert_int_equal(F.queue_calls, 6);
    /* a corrupt frame and a short one are re-queued and counted; a gap in
     * the sequence counts as dropped */
    assert_int_equal(deliver(LC_DONE_ERROR, 14, NULL), 2);
    assert_int_equal(deliver(LC_DONE_OK, 15, short_used), 0);
    assert_int_equal(dhpsf_capture_next(cap, &g, 30), DHPSF_CAPTURE_TIMEOUT);
    assert_int_equal(st->skipped_error, 1);
    assert_int_equal(st->skipped_short, 1);
    assert_int_equal(st->timeouts, 1);
    assert_int_equal(n_pending(), 2); /* both back with the camera */
    assert_int_equal(deliver(LC_DONE_OK, 19, NULL), 2);
    assert_int_equal(dhpsf_capture_next(cap, &g, 100), DHPSF_OK);
    assert_int_equal(g.index, 2);
    assert_int_equal(st->dropped, 3); /* 16, 17, 18 */
    assert_int_equal(st->delivered, 5);
    /* stop: the camera cancels what it holds; held frames stay valid */
    assert_int_equal(dhpsf_capture_stop(cap), DHPSF_OK);
    assert_int_equal(n_pending(), 0);
    assert_int_equal(lc_cap_in_flight(cap), 0);
    assert_int_equal(dhpsf_capture_next(cap, &g, 10), DHPSF_ERR_STATE);
    assert_int_equal(dhpsf_capture_stop(cap), DHPSF_OK);
    assert_int_equal(F.stop_calls, 1);
    assert_int_equal(dhpsf_capture_release(cap, &f[1]), DHPSF_OK); /* waits for the next start */
    assert_int_equal(n_pending(), 0);
    /* start again: every buffer but the held ones (f[3], g) is queued */
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(n_pending(), 2);
    assert_int_equal(dhpsf_capture_release(cap, &g), DHPSF_OK);
    assert_int_equal(n_pending(), 3);
    close_clean(cap);
    assert_int_equal(F.destroy_in_flight, 0);
}

static void test_timeout_is_timely(void **state)
{
    dhpsf_capture_frame f;
    dhpsf_capture *cap = grey_camera(3);
    int64_t t0;
    (void)state;
    assert_int_equal(dhpsf_capture_get_info(cap)->buffers, 3);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    t0 = now_ns();
    assert_int_equal(dhpsf_capture_next(cap, &f, 0), DHPSF_CAPTURE_TIMEOUT);
    assert_int_equal(dhpsf_capture_next(cap, &f, 55), DHPSF_CAPTURE_TIMEOUT);
    assert_true(now_ns() - t0 >= 55 * 1000000LL);
    assert_true(now_ns() - t0 < 1000 * 1000000LL);
    assert_non_null(strstr(dhpsf_capture_error(cap), "no frame within 55 ms"));
    close_clean(cap);
}

/* libcamera's thread: completes queued requests as they come. */
static int producing; /* under FM */

static int still_producing(void)
{
    int p;
    pthread_mutex_lock(&FM);
    p = producing;
    pthread_mutex_unlock(&FM);
    return p;
}

static void *producer(void *arg)
{
    uint32_t seq = 0;
    (void)arg;
    while (still_producing()) {
        if (deliver(LC_DONE_OK, seq, NULL) >= 0) seq++;
        else sleep_ms(1);
    }
    return NULL;
}

static void test_completions_from_another_thread(void **state)
{
    dhpsf_capture *cap = grey_camera(4);
    dhpsf_capture_frame f;
    pthread_t th;
    uint32_t expect = 0;
    int i;
    (void)state;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    producing = 1;
    assert_int_equal(pthread_create(&th, NULL, producer, NULL), 0);
    for (i = 0; i < 300; i++) {
        assert_int_equal(dhpsf_capture_next(cap, &f, 2000), DHPSF_OK);
        assert_int_equal(f.sequence, expect++);
        assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    }
    /* stop while the producer still runs: nothing completes after */
    assert_int_equal(dhpsf_capture_stop(cap), DHPSF_OK);
    pthread_mutex_lock(&FM);
    producing = 0;
    pthread_mutex_unlock(&FM);
    pthread_join(th, NULL);
    assert_int_equal(dhpsf_capture_get_stats(cap)->delivered, 300);
    assert_int_equal(dhpsf_capture_get_stats(cap)->dropped, 0);
    assert_int_equal(lc_cap_in_flight(cap), 0);
    close_clean(cap);
}

/* ----------------------------------------------------------------- loss */

static void *unplug(void *arg)
{
    int late = *(int *)arg, s;
    sleep_ms(60);
    F.stop_err = -ENODEV; /* libcamera refuses to stop a disconnected camera */
    lc_cap_lost(F.cap, "camera '/base/fake@10' removed");
    if (late) { /* the camera hands back what it held while close waits for it */
        sleep_ms(250);
        while ((s = pop_pending()) >= 0) lc_cap_complete(F.cap, s, LC_DONE_CANCELLED, 0, 0, NULL, 0);
    }
    return NULL;
}

static void lost_while_waiting(int late)
{
    dhpsf_capture *cap = grey_camera(4);
    dhpsf_capture_frame f, held;
    pthread_t th;
    int64_t t0;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(deliver(LC_DONE_OK, 0, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &held, 100), DHPSF_OK);
    assert_int_equal(pthread_create(&th, NULL, unplug, &late), 0);
    t0 = now_ns();
    assert_int_equal(dhpsf_capture_next(cap, &f, 5000), DHPSF_ERR_DEVICE_LOST);
    assert_true(now_ns() - t0 < 1000 * 1000000LL);
    assert_non_null(strstr(dhpsf_capture_error(cap), "removed"));
    assert_non_null(strstr(dhpsf_capture_error(cap), "after 1 frames"));
    /* the frame delivered before stays readable until released */
    assert_int_equal(held.plane[0].data[0], held.plane[0].data[0]);
    assert_int_equal(dhpsf_capture_release(cap, &held), DHPSF_ERR_DEVICE_LOST);
    assert_int_equal(dhpsf_capture_next(cap, &f, 10), DHPSF_ERR_DEVICE_LOST);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_DEVICE_LOST);
    if (!late) pthread_join(th, NULL);
    t0 = now_ns();
    dhpsf_capture_close(cap);
    if (late) {
        pthread_join(th, NULL);
        assert_true(now_ns() - t0 < 450 * 1000000LL); /* did not wait the whole grace period */
    }
    assert_int_equal(F.stop_calls, 1);
    assert_int_equal(F.destroyed, 1);
    /* still held by an unstoppable camera: the glue must keep them alive */
    assert_int_equal(F.destroy_in_flight, late ? 0 : 3);
    assert_int_equal(n_mmap, n_munmap);
    fake_free();
}

static void test_lost_while_waiting(void **state)
{
    (void)state;
    lost_while_waiting(0);
    lost_while_waiting(1);
}

static void test_cancelled_request_is_loss(void **state)
{
    dhpsf_capture *cap = grey_camera(4);
    dhpsf_capture_frame f;
    (void)state;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(deliver(LC_DONE_CANCELLED, 0, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 100), DHPSF_ERR_DEVICE_LOST);
    assert_non_null(strstr(dhpsf_capture_error(cap), "cancelled while streaming"));
    close_clean(cap); /* stop works here: the camera gives back the other three */
    assert_int_equal(F.destroy_in_flight, 0);
}

static void test_queue_and_start_errors(void **state)
{
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    (void)state;
    /* ENODEV on re-queue: lost */
    cap = grey_camera(4);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    F.queue_err = -ENODEV;
    F.queue_err_after = 4;
    assert_int_equal(deliver(LC_DONE_OK, 0, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 100), DHPSF_OK);
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_ERR_DEVICE_LOST);
    assert_non_null(strstr(dhpsf_capture_error(cap), "camera lost (queueing a request)"));
    assert_int_equal(dhpsf_capture_next(cap, &f, 100), DHPSF_ERR_DEVICE_LOST);
    close_clean(cap);
    /* another errno on re-queue of a corrupt frame: an I/O error from next */
    cap = grey_camera(4);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    F.queue_err = -EINVAL;
    F.queue_err_after = 4;
    assert_int_equal(deliver(LC_DONE_ERROR, 0, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 100), DHPSF_ERR_IO);
    assert_non_null(strstr(dhpsf_capture_error(cap), "queueing a request: Invalid argument"));
    close_clean(cap);
    /* start refused */
    cap = grey_camera(4);
    F.start_err = -EBUSY;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_IO);
    assert_non_null(strstr(dhpsf_capture_error(cap), "starting the camera: Device or resource busy"));
    F.start_err = -ENODEV;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_DEVICE_LOST);
    close_clean(cap);
    /* a queue failure while starting: the camera is stopped again */
    cap = grey_camera(4);
    F.queue_err = -ENOMEM;
    F.queue_err_after = 2;
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_ERR_IO);
    assert_non_null(strstr(dhpsf_capture_error(cap), "Cannot allocate memory"));
    assert_int_equal(F.stop_calls, 1);
    assert_int_equal(n_pending(), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 10), DHPSF_ERR_STATE);
    close_clean(cap);
}

/* ----------------------------------------------------------- cancelling */

/* As dhpsf-stream does: a signal handler sets the flag. */
static volatile sig_atomic_t cancel_flag;

static void on_alarm(int sig)
{
    (void)sig;
    cancel_flag = 1;
}

static void test_cancel_while_waiting(void **state)
{
    dhpsf_capture_config cfg = cfg_of(r8, 1, 0, 0, 0);
    dhpsf_capture *cap;
    dhpsf_capture_frame f;
    struct sigaction sa;
    struct itimerval it;
    int64_t t0;
    (void)state;
    fake_reset();
    offer(LC_ROLE_RAW, LF(FCC('R', '8', ' ', ' '), 0));
    cancel_flag = 0;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_alarm;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGALRM, &sa, NULL);
    memset(&it, 0, sizeof it);
    it.it_value.tv_usec = 50000;
    cfg.cancel = &cancel_flag;
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    t0 = now_ns();
    assert_int_equal(setitimer(ITIMER_REAL, &it, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, -1), DHPSF_CAPTURE_CANCELLED);
    assert_true(now_ns() - t0 >= 45 * 1000000LL);
    assert_true(now_ns() - t0 < 1000 * 1000000LL);
    signal(SIGALRM, SIG_DFL);
    close_clean(cap);
}

/* ------------------------------------------------------ into the core */

/* The coded scene at z = 1000 mm as `bits`-bit samples. */
static void scene(uint16_t *v, int w, int h, int bits)
{
    float *src = tu_image(w, h), *img = tu_image(w, h);
    int i;
    tu_texture_leaves(src, w, h, 20.0f, 235.0f, 42);
    tu_render_pair(src, img, w, h, tu_model_theta(1000.0), tu_model_p(1000.0), 1.3);
    for (i = 0; i < w * h; i++) v[i] = (uint16_t)lrintf(img[i] * (float)(1 << (bits - 8)));
    free(src);
    free(img);
}

static const uint16_t *scene_v;

static void fill_scene(fake *f, int slot)
{
    const tfmt *t = fill_fmt;
    const int W = f->choice.stream.width, H = f->choice.stream.height;
    int x, y;
    for (y = 0; y < H; y++) {
        uint8_t *row = f->w[slot][0] + (size_t)y * f->stride;
        memset(row, 0, dhpsf_pixfmt_line_bytes(dhpsf_pixfmt_find(t->expect), W));
        for (x = 0; x < W; x++) put_sample(row, x, scene_v[y * W + x], t->packing);
    }
}

typedef struct {
    float depth[192 * 128];
    int width;
} depth_out;

static void on_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    depth_out *o = user;
    (void)plane;
    if (kind == DHPSF_ROW_DEPTH) memcpy(o->depth + (size_t)y * (size_t)o->width, data, sizeof(float) * (size_t)width);
}

static void through_core(const tfmt *t, int expect_converted)
{
    enum { W = 192, H = 128 };
    static uint16_t v[W * H];
    static float scratch[W * 32], whole[W * H];
    static depth_out a, b;
    float *planes[3] = {whole, whole, whole};
    dhpsf_capture_config cfg = cfg_of(&t->expect, 1, W, H, 4);
    dhpsf_config dc = tu_config(W, 64, 4);
    dhpsf_sink sink = {&a, on_row, NULL};
    dhpsf_capture_frame f;
    dhpsf_pixfmt_image img;
    dhpsf_capture *cap;
    dhpsf_band band;
    dhpsf_ctx *ctx;
    tu_calib cal;
    tu_ws ws;
    static double med[W * H];
    int conv = -1, i, n = 0;
    scene(v, W, H, t->bits);
    scene_v = v;
    fill_fmt = t;
    fake_reset();
    offer(LC_ROLE_RAW, t->lc);
    F.offset0 = 4096 + 40;
    F.stride_extra = 24;
    F.fill = fill_scene;
    tu_calib_default(&cal);
    dc.depth_only = 1;
    ctx = tu_ctx_new(&ws, &dc, &cal.cal, NULL);
    assert_non_null(ctx);
    cap = open_ok(&cfg);
    assert_int_equal(dhpsf_capture_start(cap), DHPSF_OK);
    assert_int_equal(deliver(LC_DONE_OK, 0, NULL), 0);
    assert_int_equal(dhpsf_capture_next(cap, &f, 100), DHPSF_OK);
    a.width = b.width = W;
    assert_true(dhpsf_capture_scratch_floats(f.fourcc, W, 1, 32) <= W * 32);
    assert_int_equal(dhpsf_capture_process(ctx, &f, &sink, 32, scratch, W * 32, &conv), DHPSF_OK);
    assert_int_equal(conv, expect_converted);
    /* the reference: the same samples converted at once and pushed whole */
    assert_int_equal(dhpsf_capture_frame_image(&f, &img), DHPSF_OK);
    assert_int_equal(dhpsf_pixfmt_convert_band(&img, 1, 0, H, planes, W, &band), DHPSF_OK);
    if (t->kind == K_MONO)
        for (i = 0; i < W * H; i++) assert_true(whole[i] == (float)v[i]);
    sink.user = &b;
    assert_int_equal(dhpsf_process_frame(ctx, &band, &sink), DHPSF_OK);
    assert_memory_equal(a.depth, b.depth, sizeof a.depth);
    /* and it is the scene's depth */
    for (i = 0; i < W * H; i++)
        if (isfinite(a.depth[i])) med[n++] = a.depth[i];
    assert_true(n > W * H / 4);
    if (fabs(tu_median(med, n) - 1000.0) > 5.0) fail_msg("%s: median depth %.1f mm", t->name, tu_median(med, n));
    assert_int_equal(dhpsf_capture_release(cap, &f), DHPSF_OK);
    close_clean(cap);
    tu_ws_free(&ws);
}

static void test_frames_into_the_core(void **state)
{
    int i;
    (void)state;
    if (tu_fixed()) skip(); /* converted bands are float */
    for (i = 0; i < NT; i++) {
        if (!strcmp(T[i].name, "R8") && T[i].planes == 1) through_core(&T[i], 0);          /* read in place */
        if (!strcmp(T[i].name, "SRGGB10_CSI2P")) through_core(&T[i], 1);                   /* converted */
        if (!strcmp(T[i].name, "SBGGR12_CSI2P")) through_core(&T[i], 1);
        if (!strcmp(T[i].name, "R10")) through_core(&T[i], 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_format_table),
        cmocka_unit_test(test_each_format_converts),
        cmocka_unit_test(test_choice_roles_and_adjustment),
        cmocka_unit_test(test_choice_errors),
        cmocka_unit_test(test_plan_arithmetic),
        cmocka_unit_test(test_setup_errors_leave_nothing),
        cmocka_unit_test(test_request_cycling),
        cmocka_unit_test(test_timeout_is_timely),
        cmocka_unit_test(test_completions_from_another_thread),
        cmocka_unit_test(test_lost_while_waiting),
        cmocka_unit_test(test_cancelled_request_is_loss),
        cmocka_unit_test(test_queue_and_start_errors),
        cmocka_unit_test(test_cancel_while_waiting),
        cmocka_unit_test(test_frames_into_the_core),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
