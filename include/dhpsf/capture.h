/*
 * dhpsf capture: a backend-neutral camera interface for the ports (V4L2 and
 * libcamera). Not part of the core library: link libdhpsf_capture.a
 * (ports/), which allocates its handle and talks to the operating system.
 *
 * Life of a stream:
 *   dhpsf_capture_open      device, format and size negotiated, buffers set up
 *   dhpsf_capture_get_info  what the device actually gave (size, stride ...)
 *   dhpsf_capture_start     streaming on
 *   dhpsf_capture_next      the next good frame, pointing into the device's
 *                           buffer (no copy) ...
 *   dhpsf_capture_process   ... run through the core band by band ...
 *   dhpsf_capture_release   ... and handed back to the device
 *   dhpsf_capture_close     streaming off, buffers unmapped, device closed
 *                           (also after any error, from any state)
 * or dhpsf_capture_run, which loops next/callback/release.
 *
 * Frames the device marks as corrupt, and frames with fewer bytes than the
 * negotiated format needs, are handed back at once and only counted
 * (dhpsf_capture_stats). Interrupted and would-block system calls are
 * retried. A device that vanishes mid-stream gives DHPSF_ERR_DEVICE_LOST;
 * frames delivered before stay valid until released.
 *
 * The handle is opaque. Writing a backend: ports/capture/capture_ops.h
 * (not installed) has the ops table its handle starts with.
 */
#ifndef DHPSF_CAPTURE_H
#define DHPSF_CAPTURE_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include "dhpsf/dhpsf.h"
#include "dhpsf/pixfmt.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    DHPSF_CAPTURE_V4L2 = 1,
    DHPSF_CAPTURE_LIBCAMERA = 2 /* ports/capture/libcamera, when the capture library is built with it
                                   (-DDHPSF_HAVE_LIBCAMERA); device = its camera id */
} dhpsf_capture_backend;

#define DHPSF_CAPTURE_MAX_PLANES 3
#define DHPSF_CAPTURE_MAX_OFFERED 64

/* What the caller asks for. Zero fields take the defaults. */
typedef struct {
    int width, height;          /* wanted frame size; 0×0 = the device's current size.
                                   The device may adjust it: read dhpsf_capture_info. */
    const uint32_t *formats;    /* fourccs (pixfmt.h) in order of preference; NULL = the
                                   default list (dhpsf_capture_default_formats) */
    int n_formats;
    int buffers;                /* buffers to ask for, 0 → 4, at least 3 are asked; the
                                   device may grant fewer (2 are the minimum accepted) */
    /* Optional: when *cancel becomes non-zero (a signal handler sets it), a
     * waiting dhpsf_capture_next returns DHPSF_CAPTURE_CANCELLED. */
    const volatile sig_atomic_t *cancel;
} dhpsf_capture_config;

/* What the device gave: honour these, never what was asked. */
typedef struct {
    dhpsf_capture_backend backend;
    uint32_t fourcc;
    int width, height;
    int mem_planes;                              /* buffers per frame */
    size_t stride[DHPSF_CAPTURE_MAX_PLANES];     /* bytes per line (bytesperline) */
    size_t plane_size[DHPSF_CAPTURE_MAX_PLANES]; /* bytes per buffer (sizeimage) */
    size_t frame_bytes[DHPSF_CAPTURE_MAX_PLANES];/* fewest bytesused a frame may have */
    int buffers;                                 /* buffers granted and mapped */
    int multiplanar;                             /* 1: V4L2 multi-planar API */
    char driver[32], card[64], bus[64];          /* NUL-terminated */
    uint32_t offered[DHPSF_CAPTURE_MAX_OFFERED]; /* formats the device lists, in its order */
    int n_offered;
} dhpsf_capture_info;

typedef struct {
    const uint8_t *data;   /* first byte of the image in this plane */
    size_t stride;         /* bytes per line */
    size_t bytesused;      /* bytes of image data from `data` on */
} dhpsf_capture_plane;

/* One frame, pointing into the device's buffer until released. */
typedef struct {
    uint32_t fourcc;
    int width, height;
    int mem_planes;
    dhpsf_capture_plane plane[DHPSF_CAPTURE_MAX_PLANES];
    uint32_t sequence;     /* the device's frame counter */
    int64_t timestamp_ns;  /* capture time, see DHPSF_FRAME_TS_MONOTONIC */
    uint32_t flags;        /* DHPSF_FRAME_* */
    int index;             /* the backend's buffer id */
} dhpsf_capture_frame;

/* timestamp_ns is on CLOCK_MONOTONIC (comparable with clock_gettime). */
#define DHPSF_FRAME_TS_MONOTONIC 1u

typedef struct {
    uint64_t delivered;        /* good frames returned by next */
    uint64_t skipped_error;    /* marked corrupt by the device (V4L2_BUF_FLAG_ERROR) */
    uint64_t skipped_short;    /* fewer bytes than the format needs */
    uint64_t dropped;          /* gaps in the device's sequence numbers */
    uint64_t retried_eintr;    /* system calls interrupted and retried */
    uint64_t retried_eagain;   /* wake-ups with no frame ready */
    uint64_t timeouts;         /* next calls that saw no frame in time */
} dhpsf_capture_stats;

/* Positive results of dhpsf_capture_next: no frame, and no error. */
enum {
    DHPSF_CAPTURE_TIMEOUT = 1,   /* no frame within the timeout */
    DHPSF_CAPTURE_CANCELLED = 2  /* *cfg.cancel became non-zero */
};

/* An open device (opaque). */
typedef struct dhpsf_capture dhpsf_capture;

/* The preference list used when cfg.formats is NULL: raw grey deepest
 * first, then raw Bayer, then what an ISP outputs (the ISP's denoising and
 * sharpening change the PSF; raw frames are closer to the calibration). */
DHPSF_API const uint32_t *dhpsf_capture_default_formats(int *n);

/*
 * Opens `device` with `backend` (V4L2: a path such as /dev/video0). cfg may
 * be NULL (all defaults). On failure *cap is NULL, the returned code says
 * what kind of failure (DHPSF_ERR_IO: cannot open / not a capture device;
 * DHPSF_ERR_FORMAT: no format of the list; DHPSF_ERR_SIZE: the device's
 * buffers are smaller than its format; DHPSF_ERR_ARG), and err (if not
 * NULL, errlen bytes) receives one line of detail without a trailing newline.
 */
DHPSF_API dhpsf_err dhpsf_capture_open(dhpsf_capture **cap, dhpsf_capture_backend backend, const char *device,
                             const dhpsf_capture_config *cfg, char *err, size_t errlen);

DHPSF_API const dhpsf_capture_info *dhpsf_capture_get_info(const dhpsf_capture *cap);
DHPSF_API dhpsf_err dhpsf_capture_start(dhpsf_capture *cap);

/*
 * Waits up to timeout_ms (< 0: forever) for the next good frame. Returns
 * DHPSF_OK with *frame filled, DHPSF_CAPTURE_TIMEOUT or _CANCELLED (frame
 * untouched), or a negative dhpsf_err: DHPSF_ERR_DEVICE_LOST (ENODEV, EIO),
 * DHPSF_ERR_STATE (not started, or every buffer is held by the caller),
 * DHPSF_ERR_IO (anything else; see dhpsf_capture_error).
 */
DHPSF_API int dhpsf_capture_next(dhpsf_capture *cap, dhpsf_capture_frame *frame, int timeout_ms);

/* Hands a frame from next back to the device. */
DHPSF_API dhpsf_err dhpsf_capture_release(dhpsf_capture *cap, const dhpsf_capture_frame *frame);

DHPSF_API dhpsf_err dhpsf_capture_stop(dhpsf_capture *cap);

/* Stops, unmaps, closes and frees; any state, NULL is fine. Frames not yet
 * released become invalid. */
DHPSF_API void dhpsf_capture_close(dhpsf_capture *cap);

DHPSF_API const dhpsf_capture_stats *dhpsf_capture_get_stats(const dhpsf_capture *cap);

/* One line about the last failure ("" when none). */
DHPSF_API const char *dhpsf_capture_error(const dhpsf_capture *cap);

/*
 * Callback loop: next → fn → release, until fn returns non-zero (returns
 * DHPSF_OK), max_frames good frames went through (0 = no limit; DHPSF_OK),
 * a cancel (DHPSF_CAPTURE_CANCELLED), a timeout (DHPSF_CAPTURE_TIMEOUT) or an
 * error (negative). The stream must be started.
 */
typedef int (*dhpsf_capture_fn)(void *user, const dhpsf_capture_frame *frame);
DHPSF_API int dhpsf_capture_run(dhpsf_capture *cap, long max_frames, int timeout_ms, dhpsf_capture_fn fn, void *user);

/* ------------------------------------------------ frames into the core */

/* The pixel-format view of plane 0 of a frame (for dhpsf_pixfmt_*). */
DHPSF_API dhpsf_err dhpsf_capture_frame_image(const dhpsf_capture_frame *frame, dhpsf_pixfmt_image *img);

/*
 * Floats of scratch dhpsf_capture_process needs for frames of this format
 * and width converted band_rows rows at a time into `planes` planes:
 * planes·width·band_rows, also for formats normally read in place (a frame
 * with misaligned 16-bit rows falls back to conversion); 0 for an
 * unsupported format or a bad argument.
 */
DHPSF_API size_t dhpsf_capture_scratch_floats(uint32_t fourcc, int width, int planes, int band_rows);

/*
 * One frame through the core: its plane 0 (dhpsf_capture_frame_image)
 * handed to dhpsf_process_image (pixfmt.h), outputs through `sink`. Formats
 * the core reads directly (see dhpsf_pixfmt_band_direct) go in one band
 * without a copy; the others are converted band_rows rows at a time into
 * scratch (scratch_floats floats, see dhpsf_capture_scratch_floats): as
 * float with the float core (exact), as uint16 with the fixed-point core,
 * whose bands cannot be float, in the same memory. planes are the context's. *converted (may be NULL) tells which
 * path ran. Errors: the core's, or the converters'; DHPSF_ERR_SIZE for too
 * little scratch.
 */
DHPSF_API dhpsf_err dhpsf_capture_process(dhpsf_ctx *ctx, const dhpsf_capture_frame *frame, const dhpsf_sink *sink,
                                int band_rows, float *scratch, size_t scratch_floats, int *converted);

#ifdef __cplusplus
}
#endif
#endif /* DHPSF_CAPTURE_H */
