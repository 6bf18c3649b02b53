/* The libcamera backend of include/dhpsf/capture.h.
 *
 * A thin C++17 layer over libcamera (libcamera_backend.cpp) with its
 * bookkeeping in C (lc_core.c): the handle it returns is an ordinary
 * dhpsf_capture, driven by dhpsf_capture_start/next/release/close exactly
 * like the V4L2 one. Link libdhpsf_capture.a built with libcamera, then
 * `pkg-config --libs libcamera` and the C++ runtime (-lstdc++).
 *
 * libcamera allows one CameraManager per process: the backend starts it at
 * the first open and stops it when the last handle closes, so several
 * handles (several cameras) may be open at once. Its log goes where
 * LIBCAMERA_LOG_LEVELS / LIBCAMERA_LOG_FILE say (the backend leaves them
 * alone; dhpsf-stream defaults the levels to errors only).
 *
 * Formats: cfg->formats are the core's fourccs (pixfmt.h), mapped to
 * libcamera's (ports/capture/libcamera/lc_core.h has the table, CSI-2 packed Bayer
 * included). Raw grey and Bayer formats are asked from the camera's raw
 * stream (StreamRole::Raw), the others from its processed video stream;
 * dhpsf_capture_info says which format, size and stride the camera gave.
 * dhpsf_capture_info.driver is "libcamera vX.Y.Z", .card the camera's
 * model, .bus its id. Frames are the camera's buffers, mapped read-only.
 *
 * A camera unplugged mid-stream (libcamera's cameraRemoved, a request
 * cancelled while streaming, queueRequest failing with ENODEV) gives
 * DHPSF_ERR_DEVICE_LOST from next and release; close still frees
 * everything it safely can.
 */
#ifndef DHPSF_PORTS_LIBCAMERA_H
#define DHPSF_PORTS_LIBCAMERA_H

#include <stddef.h>
#include "dhpsf/capture.h"

#ifdef __cplusplus
extern "C" {
#endif

/*
 * As dhpsf_capture_open with DHPSF_CAPTURE_LIBCAMERA. camera_id: the
 * libcamera id (`cam -l` lists them), a 0-based index into the camera
 * list ("0", "1"), or NULL / "" for the first camera. Errors:
 * DHPSF_ERR_IO ("no camera found" when libcamera lists none, a camera id
 * not found, the camera in use, configure or buffer allocation failed),
 * DHPSF_ERR_FORMAT (no format of the list), DHPSF_ERR_SIZE (buffers
 * smaller than the frame), DHPSF_ERR_ARG. err receives one line.
 */
dhpsf_err dhpsf_libcamera_open(dhpsf_capture **cap, const char *camera_id, const dhpsf_capture_config *cfg,
                               char *err, size_t errlen);

/*
 * The cameras libcamera sees: their ids, one per line ("\n" after each),
 * NUL-terminated in buf (truncated to len). Returns how many, or a
 * negative dhpsf_err (err says why; DHPSF_ERR_IO when the camera manager
 * cannot start).
 */
int dhpsf_libcamera_list(char *buf, size_t len, char *err, size_t errlen);

/* The libcamera this was built against ("0.0.3") and the one running. */
const char *dhpsf_libcamera_build_version(void);
const char *dhpsf_libcamera_runtime_version(void);

#ifdef __cplusplus
}
#endif
#endif
