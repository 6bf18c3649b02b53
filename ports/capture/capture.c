/* The dispatcher of include/dhpsf/capture.h: dhpsf_capture_open picks the
 * back-end. It sits above the back-ends (ports/capture/v4l2/, ports/capture/libcamera/),
 * which never call up into it: what they share with it — the default
 * format list, the calls on an open handle, frames into the core — is in
 * ports/capture/capture_handle.c, below them. tests/ports/test_layers.sh checks
 * that the objects keep to this. */
#include <stdio.h>

#include "dhpsf/capture.h"
#include "v4l2/dhpsf_v4l2.h"
#ifdef DHPSF_HAVE_LIBCAMERA
#include "libcamera/dhpsf_libcamera.h"
#endif

dhpsf_err dhpsf_capture_open(dhpsf_capture **cap, dhpsf_capture_backend backend, const char *device,
                             const dhpsf_capture_config *cfg, char *err, size_t errlen)
{
    if (cap) *cap = NULL;
    if (err && errlen) err[0] = '\0';
    switch (backend) {
    case DHPSF_CAPTURE_V4L2: return dhpsf_v4l2_open(cap, device, cfg, NULL, err, errlen);
#ifdef DHPSF_HAVE_LIBCAMERA
    /* built with the libcamera backend: device is its camera id */
    case DHPSF_CAPTURE_LIBCAMERA: return dhpsf_libcamera_open(cap, device, cfg, err, errlen);
#endif
    default:
        if (err && errlen) snprintf(err, errlen, "capture backend %d is not built in", (int)backend);
        return DHPSF_ERR_ARG;
    }
}
