/* The capture back-ends' side of include/dhpsf/capture.h: the ops table every
 * handle starts with. Not installed: a program uses the opaque handle only.
 *
 * Writing a backend: the handle starts with `struct dhpsf_capture`; the
 * backend's open function fills its ops; every other call of capture.h goes
 * through them (capture_handle.c). A C++ backend defines its handle as a
 * struct whose first member is a dhpsf_capture and exports its open
 * function with C linkage. */
#ifndef DHPSF_CAPTURE_OPS_H
#define DHPSF_CAPTURE_OPS_H
#include "dhpsf/capture.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct dhpsf_capture_ops {
    const dhpsf_capture_info *(*info)(const dhpsf_capture *cap);
    dhpsf_err (*start)(dhpsf_capture *cap);
    int (*next)(dhpsf_capture *cap, dhpsf_capture_frame *frame, int timeout_ms);
    dhpsf_err (*release)(dhpsf_capture *cap, const dhpsf_capture_frame *frame);
    dhpsf_err (*stop)(dhpsf_capture *cap);
    void (*close)(dhpsf_capture *cap);
    const dhpsf_capture_stats *(*stats)(const dhpsf_capture *cap);
    const char *(*error)(const dhpsf_capture *cap);
} dhpsf_capture_ops;

/* Every backend's handle begins with this. */
struct dhpsf_capture {
    const dhpsf_capture_ops *ops;
};

#ifdef __cplusplus
}
#endif
#endif
