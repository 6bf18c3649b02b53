// libcamera backend (dhpsf_libcamera.h): the glue between libcamera's C++
// API and the port's bookkeeping in lc_core.c. Everything here is a call
// into libcamera or a callback from it; decisions live in lc_core.c, where
// tests reach them without a camera.
//
// Threads: libcamera emits requestCompleted and cameraRemoved on its own
// thread. Callbacks reach the handle only through a Glue object whose
// mutex and `detached` flag close that door before the handle is freed.
// Lock order: g_reg -> Glue::m -> lc_core's lock; no lock is held across a
// blocking libcamera call (stop, configure ...), which may wait for the
// very thread that runs the callbacks.
//
// libcamera versions: one source for Debian's 0.0.3 up to 0.7.x. The API
// changes on this file's path, each checked in the headers of 0.0.3
// (Debian's libcamera-dev), 0.5.2 and 0.7.2 (../shared/third-party/), and
// how the code meets them (docs/libcamera.md, "libcamera versions"):
//  - FrameBuffer::planes(): const std::vector<Plane> & up to 0.5.x, a
//    Span<const Plane> by value from 0.6 (0.5.2 has the vector, 0.7.2 the
//    Span): PlaneList below, at that version.
//  - Camera::generateConfiguration(): const StreamRoles & (a vector) in
//    0.0.3, Span<const StreamRole> plus an initializer_list overload from
//    0.1 (StreamRoles is gone by 0.5.2): called with a braced list, which
//    both take.
//  - CameraConfiguration::transform (0.0.3, 0.1) became orientation (0.2):
//    not touched, so each release's default (no rotation or flip asked)
//    applies; see the orientation note in docs/libcamera.md.
//  - FrameMetadata::FrameStartup (in 0.5.2, not in 0.0.3): a frame the IPA
//    marks unusable while it starts; falls into "not FrameSuccess" below,
//    so it is re-queued and counted as skipped_error, as libcamera advises.
//  - control renames (0.5) and Request::metadata() const (0.7): the port
//    reads no control and no request metadata, only properties::Model,
//    which every release has.
//  - the soname is libcamera.so.MAJOR.MINOR: a build runs only with the
//    release it was built against.

#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <libcamera/camera.h>
#include <libcamera/camera_manager.h>
#include <libcamera/formats.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/property_ids.h>
#include <libcamera/request.h>
#include <libcamera/stream.h>
#if __has_include(<libcamera/version.h>)
#include <libcamera/version.h>
#endif

extern "C" {
#include "dhpsf_libcamera.h"
#include "lc_core.h"
}

// The version: libcamera/version.h where the release has it, else what the
// build found with pkg-config (mk/libcamera.mk passes -DDHPSF_LC_MAJOR=...).
#if defined(LIBCAMERA_VERSION_MAJOR)
#define LC_MAJOR LIBCAMERA_VERSION_MAJOR
#define LC_MINOR LIBCAMERA_VERSION_MINOR
#define LC_PATCH LIBCAMERA_VERSION_PATCH
#elif defined(DHPSF_LC_MAJOR)
#define LC_MAJOR DHPSF_LC_MAJOR
#define LC_MINOR DHPSF_LC_MINOR
#define LC_PATCH DHPSF_LC_PATCH
#else
#error "libcamera version unknown: no libcamera/version.h and no -DDHPSF_LC_MAJOR"
#endif
#define LC_AT_LEAST(a, b, c) \
    (LC_MAJOR > (a) || (LC_MAJOR == (a) && (LC_MINOR > (b) || (LC_MINOR == (b) && LC_PATCH >= (c)))))
static_assert(LC_AT_LEAST(0, 0, 3), "the libcamera port needs libcamera 0.0.3 or later");

// FrameBuffer::planes(): a vector by reference until 0.6, a Span from 0.6.
#if LC_AT_LEAST(0, 6, 0)
using PlaneList = libcamera::Span<const libcamera::FrameBuffer::Plane>;
#else
using PlaneList = const std::vector<libcamera::FrameBuffer::Plane> &;
#endif

#define LC_STR2(x) #x
#define LC_STR(x) LC_STR2(x)

using namespace libcamera;

// The mapping table of lc_core.h is checked against the installed headers:
// a libcamera whose formats differ fails the build instead of the picture.
#define LC_CHECK(dh, nm, cc, mod, np)                                                    \
    static_assert(formats::nm.fourcc() == (uint32_t)(cc) && formats::nm.modifier() == (uint64_t)(mod), \
                  "lc_core.h disagrees with libcamera::formats::" #nm);
LC_FORMATS_0_0_3(LC_CHECK)
#undef LC_CHECK

namespace {

void put(char *err, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
void put(char *err, size_t len, const char *fmt, ...)
{
    if (!err || !len) return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, len, fmt, ap);
    va_end(ap);
}

struct Glue;

// ------------------------------------------------ the process's manager
// libcamera allows one CameraManager per process. It lives while a handle
// (or an orphan, see Glue::destroy) needs it. Heap-allocated and never
// freed, so no static destructor runs at exit behind an open handle.
struct Shared {
    std::mutex life;                     // creation and destruction of cm
    std::unique_ptr<CameraManager> cm;
    int refs = 0;
    std::mutex reg;                      // the open handles, for cameraRemoved
    std::vector<Glue *> open;
};

Shared &shared()
{
    static Shared *s = new Shared;
    return *s;
}

void on_camera_removed(std::shared_ptr<Camera> camera);

// Starts the manager at the first reference. 0 or a negative errno.
int manager_ref(CameraManager **out)
{
    Shared &s = shared();
    std::lock_guard<std::mutex> g(s.life);
    if (!s.cm) {
        std::unique_ptr<CameraManager> cm(new CameraManager);
        int r = cm->start();
        if (r < 0) return r;
        cm->cameraRemoved.connect(&on_camera_removed);
        s.cm = std::move(cm);
    }
    s.refs++;
    *out = s.cm.get();
    return 0;
}

void manager_unref()
{
    Shared &s = shared();
    std::unique_ptr<CameraManager> gone;
    {
        std::lock_guard<std::mutex> g(s.life);
        if (--s.refs == 0) gone = std::move(s.cm);
    }
    // The destructor stops libcamera's thread, which may be waiting for
    // the registry lock in on_camera_removed: no lock of ours held here.
    gone.reset();
}

// ------------------------------------------------------- one open camera
struct Glue {
    std::mutex m;            // guards core and detached against callbacks
    dhpsf_capture *core = nullptr;
    bool detached = false;

    CameraManager *cm = nullptr;
    std::shared_ptr<Camera> camera;
    bool acquired = false;
    bool connected = false;
    std::unique_ptr<CameraConfiguration> config[LC_ROLES];
    Size default_size[LC_ROLES];
    Stream *stream = nullptr;
    std::unique_ptr<FrameBufferAllocator> alloc;
    std::vector<std::unique_ptr<Request>> requests;
    std::string id;

    void on_request_completed(Request *request);
    void teardown(int in_flight);
};

// On libcamera's thread: nothing may throw out of here.
void on_camera_removed(std::shared_ptr<Camera> camera)
{
    Shared &s = shared();
    std::lock_guard<std::mutex> g(s.reg);
    for (Glue *glue : s.open) {
        if (glue->camera != camera) continue;
        char why[LC_ERRLEN];
        std::snprintf(why, sizeof why, "camera '%s' removed", glue->id.c_str());
        std::lock_guard<std::mutex> h(glue->m);
        if (!glue->detached && glue->core) lc_cap_lost(glue->core, why);
    }
}

void Glue::on_request_completed(Request *request)
{
    std::lock_guard<std::mutex> g(m);
    if (detached || !core) return;
    const int slot = (int)request->cookie();
    size_t used[DHPSF_CAPTURE_MAX_PLANES] = {0, 0, 0};
    int status = LC_DONE_OK, np = 0;
    uint32_t seq = 0;
    uint64_t ts = 0;
    FrameBuffer *fb = request->findBuffer(stream);
    if (request->status() == Request::RequestCancelled) {
        status = LC_DONE_CANCELLED;
    } else if (!fb) {
        status = LC_DONE_ERROR;
    } else {
        const FrameMetadata &md = fb->metadata();
        status = md.status == FrameMetadata::FrameSuccess ? LC_DONE_OK
                 : md.status == FrameMetadata::FrameCancelled ? LC_DONE_CANCELLED
                                                              : LC_DONE_ERROR;
        seq = md.sequence;
        ts = md.timestamp;
        for (const FrameMetadata::Plane &p : md.planes()) {
            if (np == DHPSF_CAPTURE_MAX_PLANES) break;
            used[np++] = p.bytesused;
        }
    }
    lc_cap_complete(core, slot, status, seq, ts, used, np);
}

// Frees what libcamera gave, in the order it wants. in_flight > 0: the
// camera could not be stopped (unplugged) and still holds requests; they,
// their buffers and the camera stay alive, unreferenced (a deliberate leak
// on that path only: freeing them would hand libcamera dangling pointers).
void Glue::teardown(int in_flight)
{
    {
        Shared &s = shared();
        std::lock_guard<std::mutex> g(s.reg);
        for (auto it = s.open.begin(); it != s.open.end(); ++it)
            if (*it == this) {
                s.open.erase(it);
                break;
            }
    }
    {
        std::lock_guard<std::mutex> g(m);
        detached = true;
        core = nullptr;
    }
    if (in_flight > 0) return; // the orphan keeps its manager reference too
    if (connected) camera->requestCompleted.disconnect(this, &Glue::on_request_completed);
    requests.clear();
    alloc.reset();
    for (auto &c : config) c.reset();
    if (acquired) camera->release();
    camera.reset();
    if (cm) manager_unref();
    delete this;
}

// ------------------------------------------------ lc_core's camera ops
int op_start(void *cam)
{
    Glue *g = static_cast<Glue *>(cam);
    return g->camera->start();
}

int op_queue(void *cam, int slot)
{
    Glue *g = static_cast<Glue *>(cam);
    Request *r = g->requests[(size_t)slot].get();
    if (r->status() != Request::RequestPending) r->reuse(Request::ReuseBuffers);
    return g->camera->queueRequest(r);
}

int op_stop(void *cam)
{
    Glue *g = static_cast<Glue *>(cam);
    return g->camera->stop();
}

void op_destroy(void *cam, int in_flight) { static_cast<Glue *>(cam)->teardown(in_flight); }

const lc_camera_ops camera_ops = {op_start, op_queue, op_stop, op_destroy};

// ------------------------------------------- lc_core's configuration ops
const StreamRole role_of[LC_ROLES] = {StreamRole::Raw, StreamRole::VideoRecording};

int cfg_formats(void *cam, int role, lc_format *out, int max)
{
    Glue *g = static_cast<Glue *>(cam);
    CameraConfiguration *c = g->config[role].get();
    if (!c || c->empty()) return -1;
    int n = 0;
    for (const PixelFormat &f : c->at(0).formats().pixelformats()) {
        if (n == max) break;
        out[n].fourcc = f.fourcc();
        out[n].modifier = f.modifier();
        n++;
    }
    return n;
}

int cfg_validate(void *cam, int role, lc_stream_cfg *sc)
{
    Glue *g = static_cast<Glue *>(cam);
    CameraConfiguration *c = g->config[role].get();
    if (!c || c->empty()) return LC_INVALID;
    StreamConfiguration &s = c->at(0);
    s.pixelFormat = PixelFormat(sc->format.fourcc, sc->format.modifier);
    s.size = sc->width > 0 ? Size((unsigned)sc->width, (unsigned)sc->height) : g->default_size[role];
    s.bufferCount = (unsigned)sc->buffer_count;
    s.stride = 0; // the camera's choice
    s.frameSize = 0;
    const CameraConfiguration::Status st = c->validate();
    sc->format.fourcc = s.pixelFormat.fourcc();
    sc->format.modifier = s.pixelFormat.modifier();
    sc->width = (int)s.size.width;
    sc->height = (int)s.size.height;
    sc->stride = s.stride;
    sc->frame_size = s.frameSize;
    sc->buffer_count = (int)s.bufferCount;
    return st == CameraConfiguration::Valid ? LC_VALID : st == CameraConfiguration::Adjusted ? LC_ADJUSTED : LC_INVALID;
}

const lc_config_ops config_ops = {cfg_formats, cfg_validate};

std::unique_ptr<CameraConfiguration> generate(Camera *camera, StreamRole role)
{
    // 0.0.3 builds a StreamRoles vector from the list, 0.1+ takes it as an
    // initializer_list.
    return camera->generateConfiguration({role});
}

std::string list_ids(const std::vector<std::shared_ptr<Camera>> &cams)
{
    std::string s;
    for (size_t i = 0; i < cams.size(); i++) s += (i ? ", " : "") + cams[i]->id();
    return s;
}

// The camera by id, by index, or the first. nullptr with err set.
std::shared_ptr<Camera> pick(CameraManager *cm, const char *want, char *err, size_t errlen)
{
    std::vector<std::shared_ptr<Camera>> cams = cm->cameras();
    if (cams.empty()) {
        put(err, errlen,
            "libcamera: no camera found (libcamera %s lists none: is a camera connected, its driver loaded, "
            "and libcamera's pipeline handler for it installed?)",
            CameraManager::version().c_str());
        return nullptr;
    }
    if (!want || !want[0]) return cams[0];
    for (auto &c : cams)
        if (c->id() == want) return c;
    char *end = nullptr;
    errno = 0;
    unsigned long k = strtoul(want, &end, 10);
    if (end && *end == '\0' && errno == 0 && want[0] >= '0' && want[0] <= '9' && k < cams.size()) return cams[k];
    put(err, errlen, "libcamera: camera '%s' not found (cameras: %s)", want, list_ids(cams).c_str());
    return nullptr;
}

dhpsf_err open_glue(Glue *g, dhpsf_capture **out, const char *camera_id, const dhpsf_capture_config *cfg,
                    char *err, size_t errlen);

// Owns the Glue until the core does: every failure, thrown or returned,
// goes through teardown.
dhpsf_err open_camera(dhpsf_capture **out, const char *camera_id, const dhpsf_capture_config *cfg, char *err,
                      size_t errlen)
{
    Glue *g = new Glue;
    dhpsf_err e;
    try {
        e = open_glue(g, out, camera_id, cfg, err, errlen);
    } catch (...) {
        g->teardown(0);
        throw;
    }
    if (e != DHPSF_OK) g->teardown(0);
    return e;
}

dhpsf_err open_glue(Glue *g, dhpsf_capture **out, const char *camera_id, const dhpsf_capture_config *cfg,
                    char *err, size_t errlen)
{
    int r = manager_ref(&g->cm);
    if (r < 0) {
        g->cm = nullptr;
        put(err, errlen, "libcamera: cannot start the camera manager: %s", strerror(-r));
        return DHPSF_ERR_IO;
    }
    g->camera = pick(g->cm, camera_id, err, errlen);
    if (!g->camera) return DHPSF_ERR_IO;
    g->id = g->camera->id();
    const char *id = g->id.c_str();
    r = g->camera->acquire();
    if (r < 0) {
        put(err, errlen, "%s: cannot acquire the camera: %s", id,
            r == -EBUSY ? "in use by another program" : strerror(-r));
        return r == -ENODEV ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    g->acquired = true;

    for (int role = 0; role < LC_ROLES; role++) {
        g->config[role] = generate(g->camera.get(), role_of[role]);
        if (g->config[role] && !g->config[role]->empty()) g->default_size[role] = g->config[role]->at(0).size;
        else g->config[role].reset();
    }
    lc_choice choice;
    char why[LC_ERRLEN];
    dhpsf_err e = lc_choose(&config_ops, g, cfg, &choice, why, sizeof why);
    if (e != DHPSF_OK) {
        put(err, errlen, "%s: %s", id, why);
        return e;
    }
    CameraConfiguration *conf = g->config[choice.role].get();
    // Another role's object must not outlive the configured one's streams.
    for (int role = 0; role < LC_ROLES; role++)
        if (role != choice.role) g->config[role].reset();
    r = g->camera->configure(conf);
    if (r < 0) {
        put(err, errlen, "%s: configure failed: %s", id, strerror(-r));
        return r == -ENODEV ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    g->stream = conf->at(0).stream();
    if (!g->stream) {
        put(err, errlen, "%s: configure gave no stream", id);
        return DHPSF_ERR_IO;
    }
    // What is configured now is what counts.
    const StreamConfiguration &sc = g->stream->configuration();
    if (sc.pixelFormat.fourcc() != choice.stream.format.fourcc ||
        sc.pixelFormat.modifier() != choice.stream.format.modifier) {
        put(err, errlen, "%s: configure changed the pixel format to %s", id, sc.pixelFormat.toString().c_str());
        return DHPSF_ERR_FORMAT;
    }
    choice.stream.width = (int)sc.size.width;
    choice.stream.height = (int)sc.size.height;
    if (sc.stride) choice.stream.stride = sc.stride;

    g->alloc.reset(new FrameBufferAllocator(g->camera));
    r = g->alloc->allocate(g->stream);
    if (r < 0) {
        put(err, errlen, "%s: cannot allocate buffers: %s", id, strerror(-r));
        return r == -ENODEV ? DHPSF_ERR_DEVICE_LOST : DHPSF_ERR_IO;
    }
    const std::vector<std::unique_ptr<FrameBuffer>> &bufs = g->alloc->buffers(g->stream);
    const int nbuf = (int)(bufs.size() > LC_MAX_BUFFERS ? LC_MAX_BUFFERS : bufs.size());
    if (nbuf < 2) {
        put(err, errlen, "%s: libcamera allocated %d buffers (2..%d usable)", id, nbuf, LC_MAX_BUFFERS);
        return DHPSF_ERR_IO;
    }
    const int np = (int)bufs[0]->planes().size();
    if (np < 1 || np > DHPSF_CAPTURE_MAX_PLANES) {
        put(err, errlen, "%s: buffers with %d planes", id, np);
        return DHPSF_ERR_FORMAT;
    }
    std::vector<lc_plane_desc> planes;
    for (int b = 0; b < nbuf; b++) {
        PlaneList pl = bufs[(size_t)b]->planes();
        if ((int)pl.size() != np) {
            put(err, errlen, "%s: buffer %d has %zu planes, buffer 0 has %d", id, b, pl.size(), np);
            return DHPSF_ERR_FORMAT;
        }
        for (const FrameBuffer::Plane &p : pl) {
            lc_plane_desc d;
            d.fd = p.fd.get();
            d.offset = p.offset == FrameBuffer::Plane::kInvalidOffset ? (size_t)0xffffffffu : (size_t)p.offset;
            d.length = p.length;
            planes.push_back(d);
        }
        std::unique_ptr<Request> req = g->camera->createRequest((uint64_t)b);
        if (!req) {
            put(err, errlen, "%s: cannot create a request", id);
            return DHPSF_ERR_IO;
        }
        r = req->addBuffer(g->stream, bufs[(size_t)b].get());
        if (r < 0) {
            put(err, errlen, "%s: cannot add buffer %d to its request: %s", id, b, strerror(-r));
            return DHPSF_ERR_IO;
        }
        g->requests.push_back(std::move(req));
    }

    std::string model = id;
    if (auto m = g->camera->properties().get(properties::Model)) model = *m;
    const std::string driver = "libcamera " + CameraManager::version();
    lc_setup s;
    std::memset(&s, 0, sizeof s);
    s.choice = &choice;
    s.buffers = nbuf;
    s.planes = np;
    s.plane = planes.data();
    s.ops = &camera_ops;
    s.cam = g;
    s.cancel = cfg ? cfg->cancel : nullptr;
    s.driver = driver.c_str();
    s.card = model.c_str();
    s.bus = id;
    s.name = id;
    // Callbacks find no core until it exists (Glue::core stays NULL).
    g->camera->requestCompleted.connect(g, &Glue::on_request_completed);
    g->connected = true;
    {
        Shared &sh = shared();
        std::lock_guard<std::mutex> h(sh.reg);
        sh.open.push_back(g);
    }
    dhpsf_capture *core = nullptr;
    e = lc_cap_create(&core, &s, err, errlen);
    if (e != DHPSF_OK) return e;
    // From here the handle owns the glue (close -> op_destroy -> teardown).
    {
        std::lock_guard<std::mutex> h(g->m);
        g->core = core;
    }
    *out = core;
    return DHPSF_OK;
}

} // namespace

extern "C" dhpsf_err dhpsf_libcamera_open(dhpsf_capture **cap, const char *camera_id,
                                          const dhpsf_capture_config *cfg, char *err, size_t errlen)
{
    if (err && errlen) err[0] = '\0';
    if (cap) *cap = nullptr;
    if (!cap) {
        put(err, errlen, "libcamera: no handle pointer");
        return DHPSF_ERR_ARG;
    }
    // Exceptions (bad_alloc) must not cross into C.
    try {
        return open_camera(cap, camera_id, cfg, err, errlen);
    } catch (const std::exception &x) {
        put(err, errlen, "libcamera: %s", x.what());
    } catch (...) {
        put(err, errlen, "libcamera: unexpected exception");
    }
    return DHPSF_ERR_IO;
}

extern "C" int dhpsf_libcamera_list(char *buf, size_t len, char *err, size_t errlen)
{
    if (err && errlen) err[0] = '\0';
    if (buf && len) buf[0] = '\0';
    try {
        CameraManager *cm = nullptr;
        int r = manager_ref(&cm);
        if (r < 0) {
            put(err, errlen, "libcamera: cannot start the camera manager: %s", strerror(-r));
            return DHPSF_ERR_IO;
        }
        std::string text;
        std::vector<std::shared_ptr<Camera>> cams = cm->cameras();
        for (auto &c : cams) text += c->id() + "\n";
        const int n = (int)cams.size();
        cams.clear();
        manager_unref();
        if (buf && len) std::snprintf(buf, len, "%s", text.c_str());
        return n;
    } catch (...) {
        put(err, errlen, "libcamera: unexpected exception");
        return DHPSF_ERR_IO;
    }
}

extern "C" const char *dhpsf_libcamera_build_version(void)
{
    return LC_STR(LC_MAJOR) "." LC_STR(LC_MINOR) "." LC_STR(LC_PATCH);
}

extern "C" const char *dhpsf_libcamera_runtime_version(void) { return CameraManager::version().c_str(); }
