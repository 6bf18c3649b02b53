/* The libcamera port's bookkeeping, in C and free of libcamera.
 *
 * libcamera has only a C++ API, and on a machine without a camera its code
 * paths past "no camera" cannot run. So the C++ glue
 * (libcamera_backend.cpp) stays thin: it talks to libcamera and forwards
 * what it learns to this file, which holds every decision a test should
 * see (tests/ports/test_libcamera.c drives it with a fake camera):
 *
 *   formats   libcamera's pixel formats (DRM fourcc + modifier) <-> the
 *             core's converters (pixfmt.h, V4L2 fourccs);
 *   choice    which stream role and format to configure, given what the
 *             camera offers and how its validate() adjusts a request;
 *   mapping   the planes of each FrameBuffer onto CPU memory: every dmabuf
 *             mapped once over max(offset + length) of the planes in it,
 *             each plane at its offset;
 *   cycling   the capture handle (include/dhpsf/capture.h): requests
 *             queued, completed on libcamera's thread, handed out by
 *             next, re-queued by release; stop, loss and close.
 *
 * Threads: lc_cap_complete and lc_cap_lost may be called from any thread
 * (libcamera calls back on its own); every other function from the
 * thread that owns the handle. */
#ifndef DHPSF_PORTS_LC_CORE_H
#define DHPSF_PORTS_LC_CORE_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#include "dhpsf/capture.h"

#ifdef __cplusplus
extern "C" {
#endif

#define LC_MAX_BUFFERS 32
#define LC_ERRLEN 256

/* ---------------------------------------------------------------- formats */

/* libcamera::formats::*_CSI2P carry this DRM modifier (vendor MIPI = 11, 1). */
#define LC_MOD_MIPI_CSI2P ((((uint64_t)11) << 56) | 1u)

typedef struct {
    uint32_t fourcc;   /* DRM fourcc, as libcamera::PixelFormat::fourcc() */
    uint64_t modifier; /* as libcamera::PixelFormat::modifier() */
} lc_format;

/*
 * The mapping, one X(dhpsf fourcc, libcamera name, DRM fourcc, modifier,
 * FrameBuffer planes) per line. The names are those of libcamera::formats
 * (libcamera_backend.cpp checks every value against the installed headers
 * at compile time). Where libcamera and V4L2 disagree: DRM RGB888 is B,G,R
 * in memory (V4L2 BGR24), BGR888 is R,G,B (RGB24); R8/R10/R12/R16 are
 * V4L2's GREY/Y10/Y12/Y16; 16-bit RGGB Bayer is 'RGB6' in DRM, 'RG16' in
 * V4L2; a semi-planar NV12 buffer that libcamera splits into two planes is
 * the core's NV12M.
 */
#define LC_FORMATS_0_0_3(X)                                                                     \
    X(DHPSF_PIX_GREY, R8, DHPSF_FOURCC('R', '8', ' ', ' '), 0, 1)                               \
    X(DHPSF_PIX_Y10, R10, DHPSF_FOURCC('R', '1', '0', ' '), 0, 1)                               \
    X(DHPSF_PIX_Y12, R12, DHPSF_FOURCC('R', '1', '2', ' '), 0, 1)                               \
    X(DHPSF_PIX_Y10P, R10_CSI2P, DHPSF_FOURCC('R', '1', '0', ' '), LC_MOD_MIPI_CSI2P, 1)        \
    X(DHPSF_PIX_YUYV, YUYV, DHPSF_FOURCC('Y', 'U', 'Y', 'V'), 0, 1)                             \
    X(DHPSF_PIX_UYVY, UYVY, DHPSF_FOURCC('U', 'Y', 'V', 'Y'), 0, 1)                             \
    X(DHPSF_PIX_NV12, NV12, DHPSF_FOURCC('N', 'V', '1', '2'), 0, 1)                             \
    X(DHPSF_PIX_NV21, NV21, DHPSF_FOURCC('N', 'V', '2', '1'), 0, 1)                             \
    X(DHPSF_PIX_NV12M, NV12, DHPSF_FOURCC('N', 'V', '1', '2'), 0, 2)                            \
    X(DHPSF_PIX_NV21M, NV21, DHPSF_FOURCC('N', 'V', '2', '1'), 0, 2)                            \
    X(DHPSF_PIX_RGB24, BGR888, DHPSF_FOURCC('B', 'G', '2', '4'), 0, 1)                          \
    X(DHPSF_PIX_BGR24, RGB888, DHPSF_FOURCC('R', 'G', '2', '4'), 0, 1)                          \
    X(DHPSF_PIX_SRGGB8, SRGGB8, DHPSF_FOURCC('R', 'G', 'G', 'B'), 0, 1)                         \
    X(DHPSF_PIX_SGRBG8, SGRBG8, DHPSF_FOURCC('G', 'R', 'B', 'G'), 0, 1)                         \
    X(DHPSF_PIX_SGBRG8, SGBRG8, DHPSF_FOURCC('G', 'B', 'R', 'G'), 0, 1)                         \
    X(DHPSF_PIX_SBGGR8, SBGGR8, DHPSF_FOURCC('B', 'A', '8', '1'), 0, 1)                         \
    X(DHPSF_PIX_SRGGB10, SRGGB10, DHPSF_FOURCC('R', 'G', '1', '0'), 0, 1)                       \
    X(DHPSF_PIX_SGRBG10, SGRBG10, DHPSF_FOURCC('B', 'A', '1', '0'), 0, 1)                       \
    X(DHPSF_PIX_SGBRG10, SGBRG10, DHPSF_FOURCC('G', 'B', '1', '0'), 0, 1)                       \
    X(DHPSF_PIX_SBGGR10, SBGGR10, DHPSF_FOURCC('B', 'G', '1', '0'), 0, 1)                       \
    X(DHPSF_PIX_SRGGB12, SRGGB12, DHPSF_FOURCC('R', 'G', '1', '2'), 0, 1)                       \
    X(DHPSF_PIX_SGRBG12, SGRBG12, DHPSF_FOURCC('B', 'A', '1', '2'), 0, 1)                       \
    X(DHPSF_PIX_SGBRG12, SGBRG12, DHPSF_FOURCC('G', 'B', '1', '2'), 0, 1)                       \
    X(DHPSF_PIX_SBGGR12, SBGGR12, DHPSF_FOURCC('B', 'G', '1', '2'), 0, 1)                       \
    X(DHPSF_PIX_SRGGB16, SRGGB16, DHPSF_FOURCC('R', 'G', 'B', '6'), 0, 1)                       \
    X(DHPSF_PIX_SGRBG16, SGRBG16, DHPSF_FOURCC('G', 'R', '1', '6'), 0, 1)                       \
    X(DHPSF_PIX_SGBRG16, SGBRG16, DHPSF_FOURCC('G', 'B', '1', '6'), 0, 1)                       \
    X(DHPSF_PIX_SBGGR16, SBGGR16, DHPSF_FOURCC('B', 'Y', 'R', '2'), 0, 1)                       \
    X(DHPSF_PIX_SRGGB10P, SRGGB10_CSI2P, DHPSF_FOURCC('R', 'G', '1', '0'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SGRBG10P, SGRBG10_CSI2P, DHPSF_FOURCC('B', 'A', '1', '0'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SGBRG10P, SGBRG10_CSI2P, DHPSF_FOURCC('G', 'B', '1', '0'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SBGGR10P, SBGGR10_CSI2P, DHPSF_FOURCC('B', 'G', '1', '0'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SRGGB12P, SRGGB12_CSI2P, DHPSF_FOURCC('R', 'G', '1', '2'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SGRBG12P, SGRBG12_CSI2P, DHPSF_FOURCC('B', 'A', '1', '2'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SGBRG12P, SGBRG12_CSI2P, DHPSF_FOURCC('G', 'B', '1', '2'), LC_MOD_MIPI_CSI2P, 1) \
    X(DHPSF_PIX_SBGGR12P, SBGGR12_CSI2P, DHPSF_FOURCC('B', 'G', '1', '2'), LC_MOD_MIPI_CSI2P, 1)

/* Formats of later libcamera releases than Debian's 0.0.3 (not in its
 * headers, so not checked at compile time there; values from libcamera's
 * formats.yaml). */
#define LC_FORMATS_LATER(X)                                                                     \
    X(DHPSF_PIX_Y16, R16, DHPSF_FOURCC('R', '1', '6', ' '), 0, 1)                               \
    X(DHPSF_PIX_Y12P, R12_CSI2P, DHPSF_FOURCC('R', '1', '2', ' '), LC_MOD_MIPI_CSI2P, 1)

/* The core's fourcc for frames of libcamera format f whose FrameBuffers
 * have `planes` planes; 0 when the core cannot convert them. */
uint32_t lc_format_to_dhpsf(lc_format f, int planes);

/* The libcamera format that delivers the core's `fourcc` (NV12M: NV12).
 * Returns 1 and fills *out, or 0 when libcamera has none. */
int lc_format_from_dhpsf(uint32_t fourcc, lc_format *out);

/* libcamera's name ("SRGGB10_CSI2P"), or the fourcc as text with the
 * modifier in hex for formats outside the table. Returns buf. */
const char *lc_format_name(lc_format f, char *buf, size_t len);

/* 1 when the core's format is raw sensor data (Bayer or grey): asked from
 * the raw stream role first. */
int lc_format_is_raw(uint32_t fourcc);

/* ----------------------------------------------------------------- choice */

/* The stream roles the port asks for: libcamera::StreamRole::Raw, and
 * StreamRole::VideoRecording for what an ISP outputs. */
enum { LC_ROLE_RAW = 0, LC_ROLE_VIDEO = 1, LC_ROLES = 2 };

/* libcamera::CameraConfiguration::Status */
enum { LC_VALID = 0, LC_ADJUSTED = 1, LC_INVALID = 2 };

typedef struct {
    lc_format format;
    int width, height;  /* 0x0 in a request: the role's default size */
    size_t stride;      /* bytes per line of plane 0; 0 = not reported */
    size_t frame_size;  /* bytes of a frame; 0 = not reported */
    int buffer_count;
} lc_stream_cfg;

typedef struct {
    /* The formats a stream of `role` offers, in the camera's order, at
     * most max of them; -1 when the camera has no stream for that role. */
    int (*formats)(void *cam, int role, lc_format *out, int max);
    /* Puts *cfg into the role's configuration, validates it and writes
     * back what the camera made of it. Returns LC_VALID, LC_ADJUSTED or
     * LC_INVALID. */
    int (*validate)(void *cam, int role, lc_stream_cfg *cfg);
} lc_config_ops;

typedef struct {
    int role;              /* LC_ROLE_* */
    lc_stream_cfg stream;  /* as validated: honour this, not the request */
    uint32_t fourcc;       /* the core's format for one-plane buffers */
    uint32_t offered[DHPSF_CAPTURE_MAX_OFFERED]; /* the core's fourcc, or the DRM one when unknown */
    int n_offered;
} lc_choice;

/*
 * Picks the stream: for each format of cfg->formats (NULL: the default
 * list, dhpsf_capture_default_formats) in order, the raw role first for
 * raw formats and the video role first for the others, a role that offers
 * it is asked for it at cfg's size (0x0: the role's default) with
 * cfg->buffers (0 -> 4, at least 3); the first the camera validates
 * without changing the format wins, with the size, stride and buffer count
 * the camera adjusted. Errors: DHPSF_ERR_ARG (bad cfg), DHPSF_ERR_FORMAT
 * (a format dhpsf cannot convert asked, or nothing usable; err lists what
 * the camera offers), DHPSF_ERR_SIZE (a stride below one row or a frame
 * size below the image), DHPSF_ERR_IO (the camera has no stream at all).
 */
dhpsf_err lc_choose(const lc_config_ops *ops, void *cam, const dhpsf_capture_config *cfg, lc_choice *out,
                    char *err, size_t errlen);

/* ---------------------------------------------------------------- mapping */

typedef struct {
    int fd;         /* the dmabuf */
    size_t offset;  /* of the plane's first byte in the dmabuf */
    size_t length;  /* bytes of the plane */
} lc_plane_desc;

/* Identity of a dmabuf: two fds (dup()s) of one buffer share it. */
typedef struct {
    uint64_t dev, ino; /* from fstat; both 0 when fstat failed: the fd number counts */
    int fd;
} lc_buf_id;

typedef struct {
    int fd;         /* any fd of the dmabuf */
    size_t length;  /* max(offset + length) over its planes */
} lc_map_plan;

/* Groups n planes by dmabuf: maps[k] for each distinct one (at most n,
 * first-seen order), which[i] = the map of plane i. Returns the number of
 * maps, or DHPSF_ERR_SIZE when an offset + length overflows,
 * DHPSF_ERR_ARG for a negative fd, a zero length or an invalid offset
 * (libcamera's kInvalidOffset, 0xffffffff). */
int lc_plan_maps(const lc_plane_desc *planes, const lc_buf_id *ids, int n, lc_map_plan *maps, int *which);

/* ---------------------------------------------------------------- cycling */

/* What the port asks of the camera. Return 0 or a negative errno; -ENODEV
 * means the camera is gone. */
typedef struct {
    int (*start)(void *cam);
    /* Queue the request of buffer `slot` (re-using it after a completion). */
    int (*queue)(void *cam, int slot);
    /* Stop; on success every queued request has completed (cancelled,
     * through lc_cap_complete) before it returns. */
    int (*stop)(void *cam);
    /* Free the camera side. in_flight requests are still held by a camera
     * that could not be stopped (unplugged): it must keep them and their
     * buffers alive, and must call lc_cap_complete no more. */
    void (*destroy)(void *cam, int in_flight);
} lc_camera_ops;

/* mmap/munmap (tests count them); NULL members or table: the C library's. */
typedef struct {
    void *(*mmap)(void *addr, size_t len, int prot, int flags, int fd, off_t off);
    int (*munmap)(void *addr, size_t len);
} lc_sys;

typedef struct {
    const lc_choice *choice;
    int buffers;                  /* FrameBuffers, 2..LC_MAX_BUFFERS */
    int planes;                   /* planes of each, 1..DHPSF_CAPTURE_MAX_PLANES */
    const lc_plane_desc *plane;   /* buffers x planes, buffer by buffer */
    const lc_camera_ops *ops;
    void *cam;
    const lc_sys *sys;            /* may be NULL */
    const volatile sig_atomic_t *cancel; /* as dhpsf_capture_config.cancel */
    const char *driver, *card, *bus;     /* for dhpsf_capture_info; may be NULL */
    const char *name;             /* prefix of error messages, e.g. the camera id */
} lc_setup;

/*
 * Builds the capture handle: the frame layout from the choice and the
 * buffers' planes (stride of every plane, fewest bytes of a frame, each
 * plane long enough), each dmabuf mapped once, read-only. On success the
 * handle owns s->cam (ops->destroy at close); on failure nothing is mapped
 * and the caller still owns it. Errors: DHPSF_ERR_ARG, DHPSF_ERR_FORMAT
 * (plane count not the format's), DHPSF_ERR_SIZE (a plane shorter than its
 * image, stride below a row), DHPSF_ERR_IO (mmap failed, out of memory).
 */
dhpsf_err lc_cap_create(dhpsf_capture **out, const lc_setup *s, char *err, size_t errlen);

/* How a request ended (FrameMetadata::Status, or the request's own). */
enum { LC_DONE_OK = 0, LC_DONE_ERROR = 1, LC_DONE_CANCELLED = 2 };

/*
 * A request of buffer `slot` completed: status, the frame's sequence
 * number and timestamp (ns), bytes used in each of nplanes planes. Any
 * thread. Ignored for a slot the camera does not hold. A cancelled request
 * outside stop means the camera failed or went away: the handle is lost.
 */
void lc_cap_complete(dhpsf_capture *cap, int slot, int status, uint32_t sequence, uint64_t timestamp_ns,
                     const size_t *bytesused, int nplanes);

/* The camera went away (unplugged): next and release return
 * DHPSF_ERR_DEVICE_LOST from now on. Any thread. */
void lc_cap_lost(dhpsf_capture *cap, const char *why);

/* Requests the camera holds now (for tests and the glue). */
int lc_cap_in_flight(dhpsf_capture *cap);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_PORTS_LC_CORE_H */
