/* The libcamera port's bookkeeping (lc_core.h): format mapping, stream
 * choice, plane mapping and request cycling, without libcamera. */
#include <errno.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>

#include "lc_core.h"
#include "capture_ops.h"

#define DEFAULT_BUFFERS 4
#define MIN_ASKED 3
#define MIN_GRANTED 2
#define MAX_MAPS (LC_MAX_BUFFERS * DHPSF_CAPTURE_MAX_PLANES)
/* next waits in slices this long: a signal handler's cancel flag cannot
 * wake a condition variable. */
#define WAIT_SLICE_MS 20
/* close waits this long for an unplugged camera to hand its requests back. */
#define DRAIN_MS 500
/* A completion timestamp within this of CLOCK_MONOTONIC is taken as on it
 * (libcamera documents only "the system clock since an unspecified time"). */
#define MONO_WINDOW_NS ((int64_t)10 * 1000000000)
#define INVALID_OFFSET 0xffffffffu

/* ---------------------------------------------------------------- formats */

typedef struct {
    uint32_t dhpsf;
    const char *name;
    lc_format lc;
    int planes;
} fmt_entry;

#define LC_ENTRY(dh, nm, cc, mod, np) {(dh), #nm, {(cc), (mod)}, (np)},
static const fmt_entry formats[] = {LC_FORMATS_0_0_3(LC_ENTRY) LC_FORMATS_LATER(LC_ENTRY)};
#undef LC_ENTRY
#define N_FORMATS ((int)(sizeof formats / sizeof formats[0]))

static int same_format(lc_format a, lc_format b) { return a.fourcc == b.fourcc && a.modifier == b.modifier; }

uint32_t lc_format_to_dhpsf(lc_format f, int planes)
{
    int i;
    for (i = 0; i < N_FORMATS; i++)
        if (same_format(formats[i].lc, f) && formats[i].planes == planes) return formats[i].dhpsf;
    return 0;
}

int lc_format_from_dhpsf(uint32_t fourcc, lc_format *out)
{
    int i;
    for (i = 0; i < N_FORMATS; i++)
        if (formats[i].dhpsf == fourcc) {
            if (out) *out = formats[i].lc;
            return 1;
        }
    if (out) memset(out, 0, sizeof *out);
    return 0;
}

const char *lc_format_name(lc_format f, char *buf, size_t len)
{
    char cc[5];
    int i;
    if (!buf || len == 0) return "";
    for (i = 0; i < N_FORMATS; i++)
        if (same_format(formats[i].lc, f)) {
            snprintf(buf, len, "%s", formats[i].name);
            return buf;
        }
    for (i = 0; i < 4; i++) {
        unsigned char c = (unsigned char)(f.fourcc >> (8 * i));
        cc[i] = c >= 32 && c < 127 ? (char)c : '?';
    }
    cc[4] = '\0';
    for (i = 3; i > 0 && cc[i] == ' '; i--) cc[i] = '\0';
    if (f.modifier) snprintf(buf, len, "%s/0x%llx", cc, (unsigned long long)f.modifier);
    else snprintf(buf, len, "%s", cc);
    return buf;
}

int lc_format_is_raw(uint32_t fourcc)
{
    const dhpsf_pixfmt_info *f = dhpsf_pixfmt_find(fourcc);
    return f && (f->layout == DHPSF_PIXFMT_BAYER || f->layout == DHPSF_PIXFMT_MONO);
}

/* ----------------------------------------------------------------- choice */

static void put_err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;
    if (!err || errlen == 0) return;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

static int offers(const lc_format *list, int n, lc_format f)
{
    int i;
    for (i = 0; i < n; i++)
        if (same_format(list[i], f)) return 1;
    return 0;
}

static void list_text(char *out, size_t cap, const lc_format *list, int n)
{
    size_t used = 0;
    int i;
    out[0] = '\0';
    for (i = 0; i < n && used + 1 < cap; i++) {
        char name[40];
        int k = snprintf(out + used, cap - used, "%s%s", i ? " " : "", lc_format_name(list[i], name, sizeof name));
        if (k < 0) break;
        used += (size_t)k;
    }
    if (n == 0) snprintf(out, cap, "nothing");
}

dhpsf_err lc_choose(const lc_config_ops *ops, void *cam, const dhpsf_capture_config *cfg_in, lc_choice *out,
                    char *err, size_t errlen)
{
    static const char *const role_name[LC_ROLES] = {"raw", "video"};
    lc_format offered[LC_ROLES][DHPSF_CAPTURE_MAX_OFFERED];
    int n_off[LC_ROLES], r, i, k, any = 0, asked;
    dhpsf_capture_config cfg;
    const uint32_t *list;
    int n;
    if (err && errlen) err[0] = '\0';
    if (!ops || !ops->formats || !ops->validate || !out) {
        put_err(err, errlen, "bad arguments");
        return DHPSF_ERR_ARG;
    }
    memset(out, 0, sizeof *out);
    if (cfg_in) cfg = *cfg_in;
    else memset(&cfg, 0, sizeof cfg);
    if (cfg.width < 0 || cfg.height < 0 || (cfg.width == 0) != (cfg.height == 0) || cfg.buffers < 0 ||
        cfg.buffers > LC_MAX_BUFFERS || cfg.n_formats < 0 || (cfg.formats && cfg.n_formats == 0)) {
        put_err(err, errlen, "bad capture configuration");
        return DHPSF_ERR_ARG;
    }
    list = cfg.formats;
    n = cfg.n_formats;
    if (!list) list = dhpsf_capture_default_formats(&n);
    for (i = 0; i < n; i++) {
        if (!dhpsf_pixfmt_find(list[i])) {
            lc_format f;
            char name[40];
            f.fourcc = list[i];
            f.modifier = 0;
            put_err(err, errlen, "pixel format '%s' is not one dhpsf can convert", lc_format_name(f, name, sizeof name));
            return DHPSF_ERR_FORMAT;
        }
    }
    asked = cfg.buffers ? cfg.buffers : DEFAULT_BUFFERS;
    if (asked < MIN_ASKED) asked = MIN_ASKED;

    for (r = 0; r < LC_ROLES; r++) {
        n_off[r] = ops->formats(cam, r, offered[r], DHPSF_CAPTURE_MAX_OFFERED);
        if (n_off[r] > DHPSF_CAPTURE_MAX_OFFERED) n_off[r] = DHPSF_CAPTURE_MAX_OFFERED;
        if (n_off[r] >= 0) any = 1;
        /* The union, as the core names them where it can. */
        for (i = 0; i < n_off[r]; i++) {
            uint32_t f = lc_format_to_dhpsf(offered[r][i], 1);
            if (!f) f = offered[r][i].fourcc;
            for (k = 0; k < out->n_offered && out->offered[k] != f; k++) continue;
            if (k == out->n_offered && out->n_offered < DHPSF_CAPTURE_MAX_OFFERED) out->offered[out->n_offered++] = f;
        }
    }
    if (!any) {
        put_err(err, errlen, "the camera offers no stream (neither raw nor video)");
        return DHPSF_ERR_IO;
    }

    for (i = 0; i < n; i++) {
        lc_format want;
        int order[2], o, dup = 0;
        if (!lc_format_from_dhpsf(list[i], &want)) continue;
        /* NV12 and NV12M ask libcamera the same thing */
        for (k = 0; k < i; k++) {
            lc_format prev;
            if (lc_format_from_dhpsf(list[k], &prev) && same_format(prev, want)) dup = 1;
        }
        if (dup) continue;
        order[0] = lc_format_is_raw(list[i]) ? LC_ROLE_RAW : LC_ROLE_VIDEO;
        order[1] = order[0] == LC_ROLE_RAW ? LC_ROLE_VIDEO : LC_ROLE_RAW;
        for (o = 0; o < 2; o++) {
            const int role = order[o];
            lc_stream_cfg sc;
            const dhpsf_pixfmt_info *pf;
            size_t line, need;
            int st;
            char name[40];
            if (n_off[role] < 0 || !offers(offered[role], n_off[role], want)) continue;
            memset(&sc, 0, sizeof sc);
            sc.format = want;
            sc.width = cfg.width;
            sc.height = cfg.height;
            sc.buffer_count = asked;
            st = ops->validate(cam, role, &sc);
            if (st == LC_INVALID || !same_format(sc.format, want)) continue;
            pf = dhpsf_pixfmt_find(list[i]);
            lc_format_name(want, name, sizeof name);
            if (sc.width < 1 || sc.height < 1 || sc.width > 65536 || sc.height > 65536) {
                put_err(err, errlen, "the camera made an impossible size %dx%d of %s", sc.width, sc.height, name);
                return DHPSF_ERR_FORMAT;
            }
            line = dhpsf_pixfmt_line_bytes(pf, sc.width);
            if (sc.stride == 0) sc.stride = line; /* not reported: no padding */
            if (sc.stride < line) {
                put_err(err, errlen, "%s %dx%d: the camera's stride %zu is below one row (%zu bytes)", name, sc.width,
                        sc.height, sc.stride, line);
                return DHPSF_ERR_SIZE;
            }
            /* one-buffer layout: the fewest bytes a frame can take */
            need = dhpsf_pixfmt_frame_bytes(dhpsf_pixfmt_find(lc_format_to_dhpsf(want, 1)), 0, sc.width, sc.height,
                                            sc.stride);
            if (sc.frame_size != 0 && sc.frame_size < need) {
                put_err(err, errlen, "%s %dx%d: the camera's frame size %zu is below the %zu bytes of the image",
                        name, sc.width, sc.height, sc.frame_size, need);
                return DHPSF_ERR_SIZE;
            }
            if (sc.buffer_count < MIN_GRANTED) sc.buffer_count = asked;
            out->role = role;
            out->stream = sc;
            out->fourcc = lc_format_to_dhpsf(want, 1);
            return DHPSF_OK;
        }
    }
    {
        char raw[512], video[512];
        list_text(raw, sizeof raw, offered[LC_ROLE_RAW], n_off[LC_ROLE_RAW] < 0 ? 0 : n_off[LC_ROLE_RAW]);
        list_text(video, sizeof video, offered[LC_ROLE_VIDEO], n_off[LC_ROLE_VIDEO] < 0 ? 0 : n_off[LC_ROLE_VIDEO]);
        if (cfg.formats && n == 1) {
            const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(list[0]);
            put_err(err, errlen, "the camera does not capture %s (it offers %s: %s; %s: %s)", pf->name,
                    role_name[0], raw, role_name[1], video);
        } else {
            put_err(err, errlen, "no pixel format dhpsf can use (the camera offers %s: %s; %s: %s)", role_name[0],
                    raw, role_name[1], video);
        }
    }
    return DHPSF_ERR_FORMAT;
}

/* ---------------------------------------------------------------- mapping */

static int same_buf(const lc_buf_id *a, const lc_buf_id *b)
{
    if ((a->dev | a->ino) == 0 || (b->dev | b->ino) == 0) return a->fd == b->fd;
    return a->dev == b->dev && a->ino == b->ino;
}

int lc_plan_maps(const lc_plane_desc *planes, const lc_buf_id *ids, int n, lc_map_plan *maps, int *which)
{
    lc_buf_id first[MAX_MAPS];
    int i, k, nmaps = 0;
    if (!planes || !ids || !maps || !which || n < 0 || n > MAX_MAPS) return DHPSF_ERR_ARG;
    for (i = 0; i < n; i++) {
        const lc_plane_desc *p = &planes[i];
        size_t end;
        if (p->fd < 0 || p->length == 0 || p->offset == (size_t)INVALID_OFFSET) return DHPSF_ERR_ARG;
        if (p->offset > (size_t)-1 - p->length) return DHPSF_ERR_SIZE;
        end = p->offset + p->length;
        for (k = 0; k < nmaps && !same_buf(&first[k], &ids[i]); k++) continue;
        if (k == nmaps) {
            first[nmaps] = ids[i];
            maps[nmaps].fd = p->fd;
            maps[nmaps].length = 0;
            nmaps++;
        }
        if (end > maps[k].length) maps[k].length = end;
        which[i] = k;
    }
    return nmaps;
}

/* ---------------------------------------------------------------- cycling */

enum { SLOT_IDLE = 0, SLOT_QUEUED, SLOT_DONE, SLOT_HELD };

typedef struct {
    int state;
    const uint8_t *data[DHPSF_CAPTURE_MAX_PLANES];
    size_t length[DHPSF_CAPTURE_MAX_PLANES];
    /* the last completion */
    int status;
    uint32_t sequence;
    int64_t timestamp_ns;
    int ts_mono;
    size_t used[DHPSF_CAPTURE_MAX_PLANES];
} slot_t;

typedef struct {
    dhpsf_capture base; /* first: the generic layer casts */
    pthread_mutex_t lock;
    pthread_cond_t cond;
    lc_camera_ops ops;
    void *cam;
    lc_sys sys;
    const volatile sig_atomic_t *cancel;
    /* under lock */
    int streaming, stopping, lost;
    char lost_why[LC_ERRLEN];
    slot_t slot[LC_MAX_BUFFERS];
    int nslot;
    int fifo[LC_MAX_BUFFERS], fifo_head, fifo_n;
    /* owner's thread only */
    int have_seq;
    uint32_t last_seq;
    void *map_addr[MAX_MAPS];
    size_t map_len[MAX_MAPS];
    int nmaps;
    dhpsf_capture_info info;
    dhpsf_capture_stats stats;
    char name[128];
    char err[LC_ERRLEN];
} lc_cap;

static void set_err(lc_cap *c, const char *fmt, ...)
{
    va_list ap;
    int n = snprintf(c->err, sizeof c->err, "%s: ", c->name);
    va_start(ap, fmt);
    if (n > 0 && (size_t)n < sizeof c->err) vsnprintf(c->err + n, sizeof c->err - (size_t)n, fmt, ap);
    va_end(ap);
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void copy_text(char *dst, size_t cap, const char *src)
{
    snprintf(dst, cap, "%s", src ? src : "");
}

/* Under lock: marks the handle lost once, with the first reason. */
static void mark_lost(lc_cap *c, const char *why)
{
    if (!c->lost) {
        c->lost = 1;
        copy_text(c->lost_why, sizeof c->lost_why, why);
    }
    pthread_cond_broadcast(&c->cond);
}

/* Under lock: the owner's error text for a lost camera. */
static dhpsf_err lost_err(lc_cap *c)
{
    set_err(c, "camera lost (%s) after %llu frames", c->lost_why, (unsigned long long)c->stats.delivered);
    return DHPSF_ERR_DEVICE_LOST;
}

/* Errno from the camera into the interface's codes, with the message set. */
static dhpsf_err camera_err(lc_cap *c, const char *what, int r)
{
    if (r == -ENODEV) {
        mark_lost(c, what);
        return lost_err(c);
    }
    set_err(c, "%s: %s", what, strerror(-r));
    return DHPSF_ERR_IO;
}

/* Queues slot s; called with the lock held, drops it around the call
 * (libcamera may complete the request before queue returns). */
static dhpsf_err queue_slot(lc_cap *c, int s)
{
    int r;
    c->slot[s].state = SLOT_QUEUED;
    pthread_mutex_unlock(&c->lock);
    r = c->ops.queue(c->cam, s);
    pthread_mutex_lock(&c->lock);
    if (r == 0) return DHPSF_OK;
    if (c->slot[s].state == SLOT_QUEUED) c->slot[s].state = SLOT_IDLE;
    return camera_err(c, "queueing a request", r);
}

static const dhpsf_capture_info *op_info(const dhpsf_capture *cap) { return &((const lc_cap *)cap)->info; }

static const dhpsf_capture_stats *op_stats(const dhpsf_capture *cap) { return &((const lc_cap *)cap)->stats; }

static const char *op_error(const dhpsf_capture *cap) { return ((const lc_cap *)cap)->err; }

static dhpsf_err do_stop(lc_cap *c); /* with the lock held */

static dhpsf_err op_start(dhpsf_capture *cap)
{
    lc_cap *c = (lc_cap *)cap;
    dhpsf_err e = DHPSF_OK;
    int i, r;
    pthread_mutex_lock(&c->lock);
    if (c->lost) {
        e = lost_err(c);
        goto out;
    }
    if (c->streaming) goto out;
    pthread_mutex_unlock(&c->lock);
    r = c->ops.start(c->cam);
    pthread_mutex_lock(&c->lock);
    if (r != 0) {
        e = camera_err(c, "starting the camera", r);
        goto out;
    }
    c->streaming = 1;
    c->have_seq = 0;
    c->fifo_head = c->fifo_n = 0;
    for (i = 0; i < c->nslot; i++) {
        if (c->slot[i].state != SLOT_IDLE) continue; /* held frames wait for release */
        e = queue_slot(c, i);
        if (e) {
            char keep[LC_ERRLEN];
            memcpy(keep, c->err, sizeof keep);
            do_stop(c);
            memcpy(c->err, keep, sizeof keep);
            goto out;
        }
    }
out:
    pthread_mutex_unlock(&c->lock);
    return e;
}

static dhpsf_err do_stop(lc_cap *c)
{
    int i, r;
    if (!c->streaming) return DHPSF_OK;
    c->stopping = 1;
    pthread_mutex_unlock(&c->lock);
    r = c->ops.stop(c->cam);
    pthread_mutex_lock(&c->lock);
    c->stopping = 0;
    c->streaming = 0;
    c->fifo_head = c->fifo_n = 0;
    for (i = 0; i < c->nslot; i++) {
        if (c->slot[i].state == SLOT_DONE) c->slot[i].state = SLOT_IDLE;
        /* a stopped camera holds nothing; a failed stop keeps them in flight */
        if (c->slot[i].state == SLOT_QUEUED && r == 0) c->slot[i].state = SLOT_IDLE;
    }
    if (r != 0) return camera_err(c, "stopping the camera", r);
    return DHPSF_OK;
}

static dhpsf_err op_stop(dhpsf_capture *cap)
{
    lc_cap *c = (lc_cap *)cap;
    dhpsf_err e;
    pthread_mutex_lock(&c->lock);
    e = do_stop(c);
    pthread_mutex_unlock(&c->lock);
    return e;
}

static int count_state(const lc_cap *c, int state)
{
    int i, n = 0;
    for (i = 0; i < c->nslot; i++) n += c->slot[i].state == state;
    return n;
}

/* Waits on the condition for up to ms milliseconds (lock held). */
static void wait_ms(lc_cap *c, int ms)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    ts.tv_nsec += (long)ms * 1000000L;
    ts.tv_sec += ts.tv_nsec / 1000000000L;
    ts.tv_nsec %= 1000000000L;
    pthread_cond_timedwait(&c->cond, &c->lock, &ts);
}

static void unmap_all(lc_cap *c)
{
    int i;
    for (i = 0; i < c->nmaps; i++)
        if (c->map_addr[i]) c->sys.munmap(c->map_addr[i], c->map_len[i]);
    c->nmaps = 0;
}

static void op_close(dhpsf_capture *cap)
{
    lc_cap *c = (lc_cap *)cap;
    int in_flight, waited = 0;
    pthread_mutex_lock(&c->lock);
    do_stop(c);
    /* An unplugged camera may still hand requests back: give it a moment. */
    while ((in_flight = count_state(c, SLOT_QUEUED)) > 0 && waited < DRAIN_MS) {
        wait_ms(c, WAIT_SLICE_MS);
        waited += WAIT_SLICE_MS;
    }
    pthread_mutex_unlock(&c->lock);
    /* after destroy no completion can arrive, so the lock can go */
    c->ops.destroy(c->cam, in_flight);
    unmap_all(c);
    pthread_cond_destroy(&c->cond);
    pthread_mutex_destroy(&c->lock);
    free(c);
}

/* Payload of a completed slot; 0 when a plane is short. */
static int payload(const lc_cap *c, const slot_t *s, dhpsf_capture_frame *f)
{
    int p;
    for (p = 0; p < c->info.mem_planes; p++) {
        size_t used = s->used[p];
        if (used > s->length[p]) used = s->length[p]; /* never past the plane */
        if (used < c->info.frame_bytes[p]) return 0;
        f->plane[p].data = s->data[p];
        f->plane[p].stride = c->info.stride[p];
        f->plane[p].bytesused = used;
    }
    return 1;
}

static int op_next(dhpsf_capture *cap, dhpsf_capture_frame *frame, int timeout_ms)
{
    lc_cap *c = (lc_cap *)cap;
    const int64_t deadline = timeout_ms >= 0 ? mono_ns() + (int64_t)timeout_ms * 1000000 : 0;
    int rc;
    pthread_mutex_lock(&c->lock);
    for (;;) {
        dhpsf_capture_frame f;
        slot_t *s;
        int idx;
        if (c->lost) {
            rc = lost_err(c);
            break;
        }
        if (!c->streaming) {
            set_err(c, "not streaming");
            rc = DHPSF_ERR_STATE;
            break;
        }
        if (c->cancel && *c->cancel) {
            rc = DHPSF_CAPTURE_CANCELLED;
            break;
        }
        if (c->fifo_n == 0) {
            int64_t left = timeout_ms >= 0 ? deadline - mono_ns() : (int64_t)WAIT_SLICE_MS * 1000000;
            if (count_state(c, SLOT_QUEUED) == 0) {
                set_err(c, "every buffer is held by the caller: release frames first");
                rc = DHPSF_ERR_STATE;
                break;
            }
            if (left <= 0) {
                c->stats.timeouts++;
                set_err(c, "no frame within %d ms", timeout_ms);
                rc = DHPSF_CAPTURE_TIMEOUT;
                break;
            }
            wait_ms(c, left < (int64_t)WAIT_SLICE_MS * 1000000 ? (int)((left + 999999) / 1000000) : WAIT_SLICE_MS);
            continue;
        }
        idx = c->fifo[c->fifo_head];
        c->fifo_head = (c->fifo_head + 1) % LC_MAX_BUFFERS;
        c->fifo_n--;
        s = &c->slot[idx];
        if (c->have_seq && s->sequence != c->last_seq + 1u)
            c->stats.dropped += (uint32_t)(s->sequence - c->last_seq - 1u);
        c->have_seq = 1;
        c->last_seq = s->sequence;
        memset(&f, 0, sizeof f);
        if (s->status != LC_DONE_OK || !payload(c, s, &f)) {
            dhpsf_err e;
            if (s->status != LC_DONE_OK) c->stats.skipped_error++;
            else c->stats.skipped_short++;
            s->state = SLOT_IDLE;
            e = queue_slot(c, idx);
            if (e) {
                rc = e;
                break;
            }
            continue;
        }
        f.fourcc = c->info.fourcc;
        f.width = c->info.width;
        f.height = c->info.height;
        f.mem_planes = c->info.mem_planes;
        f.sequence = s->sequence;
        f.timestamp_ns = s->timestamp_ns;
        if (s->ts_mono) f.flags |= DHPSF_FRAME_TS_MONOTONIC;
        f.index = idx;
        s->state = SLOT_HELD;
        c->stats.delivered++;
        *frame = f;
        rc = DHPSF_OK;
        break;
    }
    pthread_mutex_unlock(&c->lock);
    return rc;
}

static dhpsf_err op_release(dhpsf_capture *cap, const dhpsf_capture_frame *frame)
{
    lc_cap *c = (lc_cap *)cap;
    dhpsf_err e = DHPSF_OK;
    pthread_mutex_lock(&c->lock);
    if (frame->index < 0 || frame->index >= c->nslot || c->slot[frame->index].state != SLOT_HELD) {
        set_err(c, "release of buffer %d, which the caller does not hold", frame->index);
        e = DHPSF_ERR_ARG;
    } else if (c->lost) {
        c->slot[frame->index].state = SLOT_IDLE;
        e = lost_err(c);
    } else if (!c->streaming) {
        c->slot[frame->index].state = SLOT_IDLE; /* queued at the next start */
    } else {
        e = queue_slot(c, frame->index);
    }
    pthread_mutex_unlock(&c->lock);
    return e;
}

static const dhpsf_capture_ops lc_ops = {op_info, op_start, op_next, op_release, op_stop, op_close, op_stats, op_error};

void lc_cap_complete(dhpsf_capture *cap, int slot, int status, uint32_t sequence, uint64_t timestamp_ns,
                     const size_t *bytesused, int nplanes)
{
    lc_cap *c = (lc_cap *)cap;
    int p;
    if (!c) return;
    pthread_mutex_lock(&c->lock);
    if (slot >= 0 && slot < c->nslot && c->slot[slot].state == SLOT_QUEUED) {
        slot_t *s = &c->slot[slot];
        if (c->stopping || !c->streaming) {
            s->state = SLOT_IDLE; /* stop cancels every request */
        } else if (status == LC_DONE_CANCELLED) {
            s->state = SLOT_IDLE;
            mark_lost(c, "a request was cancelled while streaming: camera unplugged or its pipeline failed");
        } else {
            const int64_t now = mono_ns(), ts = (int64_t)timestamp_ns;
            s->status = status == LC_DONE_OK ? LC_DONE_OK : LC_DONE_ERROR;
            s->sequence = sequence;
            s->timestamp_ns = ts;
            s->ts_mono = ts > 0 && ts <= now && now - ts < MONO_WINDOW_NS;
            for (p = 0; p < DHPSF_CAPTURE_MAX_PLANES; p++)
                s->used[p] = bytesused && p < nplanes ? bytesused[p] : 0;
            s->state = SLOT_DONE;
            c->fifo[(c->fifo_head + c->fifo_n) % LC_MAX_BUFFERS] = slot;
            c->fifo_n++;
        }
        pthread_cond_broadcast(&c->cond);
    }
    pthread_mutex_unlock(&c->lock);
}

void lc_cap_lost(dhpsf_capture *cap, const char *why)
{
    lc_cap *c = (lc_cap *)cap;
    if (!c) return;
    pthread_mutex_lock(&c->lock);
    mark_lost(c, why ? why : "camera removed");
    pthread_mutex_unlock(&c->lock);
}

int lc_cap_in_flight(dhpsf_capture *cap)
{
    lc_cap *c = (lc_cap *)cap;
    int n;
    if (!c) return 0;
    pthread_mutex_lock(&c->lock);
    n = count_state(c, SLOT_QUEUED);
    pthread_mutex_unlock(&c->lock);
    return n;
}

/* ----------------------------------------------------------------- create */

static void *libc_mmap(void *a, size_t n, int prot, int flags, int fd, off_t off)
{
    return mmap(a, n, prot, flags, fd, off);
}
static int libc_munmap(void *a, size_t n) { return munmap(a, n); }

/* The frame layout: fourcc for this plane count, stride and fewest bytes of
 * each plane; checks every buffer's planes against it. */
static dhpsf_err layout(lc_cap *c, const lc_setup *s)
{
    const lc_choice *ch = s->choice;
    const uint32_t fourcc = lc_format_to_dhpsf(ch->stream.format, s->planes);
    const dhpsf_pixfmt_info *pf = dhpsf_pixfmt_find(fourcc);
    char name[40];
    int b, p;
    lc_format_name(ch->stream.format, name, sizeof name);
    if (!pf) {
        set_err(c, "%s buffers come in %d planes, which dhpsf cannot read", name, s->planes);
        return DHPSF_ERR_FORMAT;
    }
    c->info.fourcc = fourcc;
    c->info.width = ch->stream.width;
    c->info.height = ch->stream.height;
    c->info.mem_planes = s->planes;
    c->info.multiplanar = s->planes > 1;
    for (p = 0; p < s->planes; p++) {
        /* libcamera reports plane 0's stride; NV12's CbCr lines are as long */
        const size_t stride = ch->stream.stride ? ch->stream.stride : dhpsf_pixfmt_line_bytes(pf, ch->stream.width);
        c->info.stride[p] = stride;
        c->info.frame_bytes[p] = dhpsf_pixfmt_frame_bytes(pf, p, ch->stream.width, ch->stream.height, stride);
        if (c->info.frame_bytes[p] == 0 || stride < dhpsf_pixfmt_line_bytes(pf, ch->stream.width)) {
            set_err(c, "%s %dx%d: plane %d stride %zu is below one row", name, ch->stream.width, ch->stream.height, p,
                    stride);
            return DHPSF_ERR_SIZE;
        }
        c->info.plane_size[p] = (size_t)-1;
        for (b = 0; b < s->buffers; b++) {
            const lc_plane_desc *d = &s->plane[b * s->planes + p];
            if (d->length < c->info.frame_bytes[p]) {
                set_err(c, "buffer %d plane %d holds %zu bytes, a %s %dx%d frame needs %zu", b, p, d->length, name,
                        ch->stream.width, ch->stream.height, c->info.frame_bytes[p]);
                return DHPSF_ERR_SIZE;
            }
            if (d->length < c->info.plane_size[p]) c->info.plane_size[p] = d->length;
        }
    }
    return DHPSF_OK;
}

static dhpsf_err map_buffers(lc_cap *c, const lc_setup *s)
{
    const int n = s->buffers * s->planes;
    lc_buf_id ids[MAX_MAPS];
    lc_map_plan plan[MAX_MAPS];
    int which[MAX_MAPS], i, nmaps;
    for (i = 0; i < n; i++) {
        struct stat st;
        memset(&ids[i], 0, sizeof ids[i]);
        ids[i].fd = s->plane[i].fd;
        if (s->plane[i].fd >= 0 && fstat(s->plane[i].fd, &st) == 0) {
            ids[i].dev = (uint64_t)st.st_dev;
            ids[i].ino = (uint64_t)st.st_ino;
        }
    }
    nmaps = lc_plan_maps(s->plane, ids, n, plan, which);
    if (nmaps < 0) {
        set_err(c, "a buffer plane has an invalid fd, offset or length");
        return (dhpsf_err)nmaps;
    }
    for (i = 0; i < nmaps; i++) {
        void *m = c->sys.mmap(NULL, plan[i].length, PROT_READ, MAP_SHARED, plan[i].fd, 0);
        if (m == MAP_FAILED) {
            set_err(c, "mmap of a dmabuf (%zu bytes): %s", plan[i].length, strerror(errno));
            return DHPSF_ERR_IO;
        }
        c->map_addr[c->nmaps] = m;
        c->map_len[c->nmaps] = plan[i].length;
        c->nmaps++;
    }
    for (i = 0; i < n; i++) {
        slot_t *sl = &c->slot[i / s->planes];
        const int p = i % s->planes;
        sl->data[p] = (const uint8_t *)c->map_addr[which[i]] + s->plane[i].offset;
        sl->length[p] = s->plane[i].length;
    }
    return DHPSF_OK;
}

dhpsf_err lc_cap_create(dhpsf_capture **out, const lc_setup *s, char *err, size_t errlen)
{
    pthread_condattr_t ca;
    lc_cap *c;
    dhpsf_err e;
    if (err && errlen) err[0] = '\0';
    if (out) *out = NULL;
    if (!out || !s || !s->choice || !s->ops || !s->ops->start || !s->ops->queue || !s->ops->stop ||
        !s->ops->destroy || !s->plane || s->buffers < MIN_GRANTED || s->buffers > LC_MAX_BUFFERS || s->planes < 1 ||
        s->planes > DHPSF_CAPTURE_MAX_PLANES) {
        put_err(err, errlen, "%s: bad camera setup (%d buffers of %d planes)", s && s->name ? s->name : "camera",
                s ? s->buffers : 0, s ? s->planes : 0);
        return DHPSF_ERR_ARG;
    }
    c = (lc_cap *)calloc(1, sizeof *c);
    if (!c) {
        put_err(err, errlen, "out of memory");
        return DHPSF_ERR_IO;
    }
    c->base.ops = &lc_ops;
    c->ops = *s->ops;
    c->cam = s->cam;
    c->sys.mmap = s->sys && s->sys->mmap ? s->sys->mmap : libc_mmap;
    c->sys.munmap = s->sys && s->sys->munmap ? s->sys->munmap : libc_munmap;
    c->cancel = s->cancel;
    c->nslot = s->buffers;
    copy_text(c->name, sizeof c->name, s->name ? s->name : "camera");
    c->info.backend = DHPSF_CAPTURE_LIBCAMERA;
    c->info.buffers = s->buffers;
    copy_text(c->info.driver, sizeof c->info.driver, s->driver ? s->driver : "libcamera");
    copy_text(c->info.card, sizeof c->info.card, s->card);
    copy_text(c->info.bus, sizeof c->info.bus, s->bus);
    memcpy(c->info.offered, s->choice->offered, sizeof c->info.offered);
    c->info.n_offered = s->choice->n_offered;
    e = layout(c, s);
    if (e == DHPSF_OK) e = map_buffers(c, s);
    if (e != DHPSF_OK) {
        put_err(err, errlen, "%s", c->err);
        unmap_all(c);
        free(c);
        return e;
    }
    if (pthread_mutex_init(&c->lock, NULL) != 0) {
        put_err(err, errlen, "%s: cannot create a mutex", c->name);
        unmap_all(c);
        free(c);
        return DHPSF_ERR_IO;
    }
    /* timed waits on the monotonic clock: immune to the wall clock's jumps */
    if (pthread_condattr_init(&ca) != 0) e = DHPSF_ERR_IO;
    else {
        if (pthread_condattr_setclock(&ca, CLOCK_MONOTONIC) != 0 || pthread_cond_init(&c->cond, &ca) != 0)
            e = DHPSF_ERR_IO;
        pthread_condattr_destroy(&ca);
    }
    if (e != DHPSF_OK) {
        put_err(err, errlen, "%s: cannot create a condition variable", c->name);
        pthread_mutex_destroy(&c->lock);
        unmap_all(c);
        free(c);
        return e;
    }
    *out = &c->base;
    return DHPSF_OK;
}
