/* The V4L2 backend of include/dhpsf/capture.h.
 *
 * dhpsf_capture_open(&cap, DHPSF_CAPTURE_V4L2, "/dev/video0", ...) lands
 * here. The backend calls the C library's open/ioctl/mmap/munmap/poll/close
 * (never libv4l2, which converts to 8-bit only and has no multi-planar API),
 * so LD_PRELOAD shims such as libcamera's v4l2-compat, or the test fake
 * tests/ports/fakev4l2, see every call. An integrator may route the calls
 * elsewhere (libv4l2's v4l2_open/v4l2_ioctl/..., a sandbox) by passing a
 * dhpsf_v4l2_sys table to dhpsf_v4l2_open. */
#ifndef DHPSF_PORTS_V4L2_H
#define DHPSF_PORTS_V4L2_H

#include <poll.h>
#include <stddef.h>
#include <sys/types.h>
#include "dhpsf/capture.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The system calls the backend makes; every member is required. */
typedef struct {
    int (*open)(const char *path, int flags);
    int (*close)(int fd);
    int (*ioctl)(int fd, unsigned long request, void *arg);
    void *(*mmap)(void *addr, size_t length, int prot, int flags, int fd, off_t offset);
    int (*munmap)(void *addr, size_t length);
    int (*poll)(struct pollfd *fds, nfds_t nfds, int timeout_ms);
} dhpsf_v4l2_sys;

/* The C library's functions. */
const dhpsf_v4l2_sys *dhpsf_v4l2_libc(void);

/* As dhpsf_capture_open with the V4L2 backend; sys NULL = dhpsf_v4l2_libc().
 * The table is copied. */
dhpsf_err dhpsf_v4l2_open(dhpsf_capture **cap, const char *device, const dhpsf_capture_config *cfg,
                          const dhpsf_v4l2_sys *sys, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif
