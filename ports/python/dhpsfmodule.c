/*
 * dhpsf for Python: a CPython extension over the public C API (docs/python.md).
 *
 *   dhpsf.Calibration(path) / Calibration.from_bytes(data)   text or blob table
 *   dhpsf.Processor(calibration, width, height, channels=None, **options)
 *   Processor.process(frame) -> dhpsf.Result (depth, confidence, restored, tiles, sigma)
 *   dhpsf.process(frame, calibration, **options)
 *
 * A port above the core: it only calls what include/dhpsf/ declares. The
 * workspace, the pthread runner (libdhpsf_threads) and the output arrays are
 * allocated here, with the GIL held; the frame is processed with the GIL
 * released, under the processor's own lock (one context serves one frame at
 * a time). Frames are read in place whenever a dhpsf_band can describe their
 * strides; anything it cannot is refused with a ValueError, never copied
 * behind the caller's back, except a Bayer mosaic, which is demosaiced by the
 * core's pixfmt converters into a buffer first (as `dhpsf --bayer` does).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <structmember.h>
#include <pythread.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dhpsf/calib_blob.h"
#include "dhpsf/dhpsf.h"
#include "dhpsf/pixfmt.h"
#include "dhpsf/threads.h"

/* A calibration file larger than this is not a calibration (the tools' limit). */
#define CAL_MAX_BYTES (4u << 20)
/* Rows of a Bayer mosaic converted per call of the core's converter. */
#define BAYER_BAND 64

static PyObject *CalibrationError;
static PyArray_Descr *tile_descr; /* theta, p, confidence, z (float32), valid (bool), sigma (float32) */

/* ================================================================ Calibration */

typedef struct {
    PyObject_HEAD
    dhpsf_calib_buf *buf; /* buf->cal is the validated view */
    PyObject *name;       /* the path given, or the name passed to from_bytes */
} CalibObject;

static PyTypeObject CalibType;

/* Raises CalibrationError("NAME:LINE: message") with filename, lineno, code
 * and field attributes. */
static void raise_calib_error(PyObject *name, int line, dhpsf_err e, const dhpsf_problem *why)
{
    PyObject *msg, *exc, *lineno, *code, *field;
    char rule[256] = "";
    if (why != NULL && why->field != NULL) {
        if (why->index >= 0)
            snprintf(rule, sizeof rule, " (%s[%d] must be %s)", why->field, why->index,
                     why->rule ? why->rule : "valid");
        else
            snprintf(rule, sizeof rule, " (%s must be %s)", why->field, why->rule ? why->rule : "valid");
    }
    if (line > 0)
        msg = PyUnicode_FromFormat("%S:%d: %s%s", name, line, dhpsf_strerror(e), rule);
    else
        msg = PyUnicode_FromFormat("%S: %s%s", name, dhpsf_strerror(e), rule);
    if (msg == NULL) return;
    exc = PyObject_CallOneArg(CalibrationError, msg);
    Py_DECREF(msg);
    if (exc == NULL) return;
    lineno = line > 0 ? PyLong_FromLong(line) : Py_NewRef(Py_None);
    code = PyLong_FromLong((long)e);
    field = (why != NULL && why->field != NULL) ? PyUnicode_FromString(why->field) : Py_NewRef(Py_None);
    if (lineno == NULL || code == NULL || field == NULL || PyObject_SetAttrString(exc, "filename", name) < 0 ||
        PyObject_SetAttrString(exc, "lineno", lineno) < 0 || PyObject_SetAttrString(exc, "code", code) < 0 ||
        PyObject_SetAttrString(exc, "field", field) < 0) {
        Py_XDECREF(lineno);
        Py_XDECREF(code);
        Py_XDECREF(field);
        Py_DECREF(exc);
        return;
    }
    Py_DECREF(lineno);
    Py_DECREF(code);
    Py_DECREF(field);
    PyErr_SetObject(CalibrationError, exc);
    Py_DECREF(exc);
}

/* A new Calibration from len bytes: a blob when they start with its magic
 * ("DHPC"), else the text format; errors name `name`. */
static PyObject *calib_from_memory(PyTypeObject *type, const char *data, size_t len, PyObject *name)
{
    CalibObject *self;
    dhpsf_calib_buf *buf;
    dhpsf_err e;
    int line = 0;
    buf = calloc(1, sizeof *buf);
    if (buf == NULL) return PyErr_NoMemory();
    e = dhpsf_calib_load(data, len, buf, &line);
    if (e != DHPSF_OK) {
        dhpsf_problem why;
        memset(&why, 0, sizeof why);
        /* An error of the whole table (no line): ask the check which member.
         * buf was zeroed, so the view holds NULL or pointers into buf. */
        if (line == 0 && buf->cal.n >= 2 && buf->cal.n <= DHPSF_CAL_MAX_SAMPLES && buf->cal.z_mm != NULL &&
            buf->cal.theta_deg != NULL && buf->cal.p_px != NULL)
            (void)dhpsf_calib_check(&buf->cal, &why);
        raise_calib_error(name, line, e, why.field ? &why : NULL);
        free(buf);
        return NULL;
    }
    self = (CalibObject *)type->tp_alloc(type, 0);
    if (self == NULL) {
        free(buf);
        return NULL;
    }
    self->buf = buf;
    self->name = Py_NewRef(name);
    return (PyObject *)self;
}

static PyObject *calib_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"path", NULL};
    PyObject *arg, *path = NULL, *fspath, *result = NULL;
    const char *cpath;
    FILE *f;
    char *data;
    size_t len;
    int err;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O:Calibration", kwlist, &arg)) return NULL;
    fspath = PyOS_FSPath(arg); /* str or bytes: the name errors give */
    if (fspath == NULL) return NULL;
    if (!PyUnicode_FSConverter(fspath, &path)) {
        Py_DECREF(fspath);
        return NULL;
    }
    cpath = PyBytes_AS_STRING(path);
    data = malloc(CAL_MAX_BYTES + 1);
    if (data == NULL) {
        Py_DECREF(path);
        Py_DECREF(fspath);
        return PyErr_NoMemory();
    }
    Py_BEGIN_ALLOW_THREADS
    f = fopen(cpath, "rb");
    err = errno;
    len = 0;
    if (f != NULL) {
        len = fread(data, 1, CAL_MAX_BYTES + 1, f);
        err = ferror(f) ? errno : 0;
        fclose(f);
    }
    Py_END_ALLOW_THREADS
    if (f == NULL || err != 0) {
        errno = err ? err : EIO;
        PyErr_SetFromErrnoWithFilenameObject(PyExc_OSError, fspath);
    } else if (len > CAL_MAX_BYTES) {
        PyErr_Format(CalibrationError, "%S: larger than %u bytes: not a calibration", fspath,
                     (unsigned)CAL_MAX_BYTES);
    } else {
        result = calib_from_memory(type, data, len, fspath);
    }
    free(data);
    Py_DECREF(path);
    Py_DECREF(fspath);
    return result;
}

static PyObject *calib_from_bytes(PyObject *cls, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"data", "name", NULL};
    Py_buffer view;
    PyObject *name = NULL, *result;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "y*|U:from_bytes", kwlist, &view, &name)) return NULL;
    if (name == NULL) {
        name = PyUnicode_FromString("<bytes>");
        if (name == NULL) {
            PyBuffer_Release(&view);
            return NULL;
        }
    } else {
        Py_INCREF(name);
    }
    if ((size_t)view.len > CAL_MAX_BYTES) {
        PyErr_Format(CalibrationError, "%S: larger than %u bytes: not a calibration", name, (unsigned)CAL_MAX_BYTES);
        result = NULL;
    } else {
        result = calib_from_memory((PyTypeObject *)cls, view.buf, (size_t)view.len, name);
    }
    PyBuffer_Release(&view);
    Py_DECREF(name);
    return result;
}

static void calib_dealloc(CalibObject *self)
{
    free(self->buf);
    Py_XDECREF(self->name);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *pair(double a, double b)
{
    return Py_BuildValue("(dd)", a, b);
}

static PyObject *calib_get_z_range(CalibObject *self, void *c)
{
    (void)c;
    return pair(self->buf->cal.z_mm[0], self->buf->cal.z_mm[self->buf->cal.n - 1]);
}
static PyObject *calib_get_theta_range(CalibObject *self, void *c)
{
    (void)c;
    return pair(self->buf->cal.theta_min_deg, self->buf->cal.theta_max_deg);
}
static PyObject *calib_get_p_range(CalibObject *self, void *c)
{
    (void)c;
    return pair(self->buf->cal.p_min_px, self->buf->cal.p_max_px);
}
static PyObject *calib_get_n(CalibObject *self, void *c)
{
    (void)c;
    return PyLong_FromLong(self->buf->cal.n);
}
static PyObject *calib_get_channels(CalibObject *self, void *c)
{
    (void)c;
    return PyLong_FromLong(self->buf->cal.channels == 3 ? 3 : 1);
}
static PyObject *calib_get_sigma(CalibObject *self, void *c)
{
    (void)c;
    return PyFloat_FromDouble(self->buf->cal.sigma_px);
}
static PyObject *calib_get_name(CalibObject *self, void *c)
{
    (void)c;
    return Py_NewRef(self->name);
}

/* A read-only float32 copy of one of the table's arrays. */
static PyObject *float_array(const float *v, int n)
{
    npy_intp dim = n;
    PyObject *a = PyArray_SimpleNew(1, &dim, NPY_FLOAT32);
    if (a == NULL) return NULL;
    memcpy(PyArray_DATA((PyArrayObject *)a), v, (size_t)n * sizeof *v);
    PyArray_CLEARFLAGS((PyArrayObject *)a, NPY_ARRAY_WRITEABLE);
    return a;
}
static PyObject *calib_get_z_mm(CalibObject *self, void *c)
{
    (void)c;
    return float_array(self->buf->cal.z_mm, self->buf->cal.n);
}
static PyObject *calib_get_theta_deg(CalibObject *self, void *c)
{
    (void)c;
    return float_array(self->buf->cal.theta_deg, self->buf->cal.n);
}
static PyObject *calib_get_p_px(CalibObject *self, void *c)
{
    (void)c;
    return float_array(self->buf->cal.p_px, self->buf->cal.n);
}

/* The table's suggested processing parameters, by Processor option name. */
static PyObject *calib_get_suggested(CalibObject *self, void *c)
{
    const dhpsf_calib *k = &self->buf->cal;
    PyObject *d = PyDict_New(), *v;
    (void)c;
    if (d == NULL) return NULL;
#define PUT(key, expr)                                                        \
    do {                                                                      \
        v = (expr);                                                           \
        if (v == NULL || PyDict_SetItemString(d, key, v) < 0) goto fail;      \
        Py_DECREF(v);                                                         \
    } while (0)
    if (k->tile) PUT("tile", PyLong_FromLong(k->tile));
    if (k->q) PUT("q", PyLong_FromLong(k->q));
    if (k->annulus_hi_px > 0) PUT("annulus", pair(k->annulus_lo_px, k->annulus_hi_px));
    if (k->smooth_px > 0) PUT("smooth", PyFloat_FromDouble(k->smooth_px));
    if (k->wiener_snr > 0) PUT("snr", PyFloat_FromDouble(k->wiener_snr));
    if (k->conf_min != 0) PUT("conf_min", PyFloat_FromDouble(k->conf_min));
#undef PUT
    return d;
fail:
    Py_XDECREF(v);
    Py_DECREF(d);
    return NULL;
}

static PyObject *calib_z(CalibObject *self, PyObject *arg)
{
    double t = PyFloat_AsDouble(arg);
    if (t == -1.0 && PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(dhpsf_calib_z(&self->buf->cal, (float)t, NULL));
}

static PyObject *calib_to_text(CalibObject *self, PyObject *unused)
{
    int n = dhpsf_calib_format(&self->buf->cal, NULL, 0);
    PyObject *s;
    char *text;
    (void)unused;
    if (n < 0) return PyErr_Format(PyExc_RuntimeError, "dhpsf_calib_format: %s", dhpsf_strerror(n));
    text = malloc((size_t)n + 1);
    if (text == NULL) return PyErr_NoMemory();
    n = dhpsf_calib_format(&self->buf->cal, text, (size_t)n + 1);
    s = n < 0 ? PyErr_Format(PyExc_RuntimeError, "dhpsf_calib_format: %s", dhpsf_strerror(n))
              : PyUnicode_DecodeASCII(text, n, NULL);
    free(text);
    return s;
}

static PyObject *calib_repr(CalibObject *self)
{
    char buf[256];
    const dhpsf_calib *k = &self->buf->cal;
    snprintf(buf, sizeof buf, "%d samples, %d channel%s, z %.6g..%.6g mm, theta %.6g..%.6g deg", k->n,
             k->channels == 3 ? 3 : 1, k->channels == 3 ? "s" : "", k->z_mm[0], k->z_mm[k->n - 1],
             k->theta_min_deg, k->theta_max_deg);
    return PyUnicode_FromFormat("<dhpsf.Calibration %R: %s>", self->name, buf);
}

static PyGetSetDef calib_getset[] = {
    {"name", (getter)calib_get_name, NULL, "the path given, or from_bytes' name", NULL},
    {"z_range", (getter)calib_get_z_range, NULL, "(first, last) z of the table, mm", NULL},
    {"theta_range", (getter)calib_get_theta_range, NULL, "valid (unwrapped) theta range, degrees", NULL},
    {"p_range", (getter)calib_get_p_range, NULL, "observed range of p (half the lobe separation), px", NULL},
    {"n_samples", (getter)calib_get_n, NULL, "samples of the table", NULL},
    {"channels", (getter)calib_get_channels, NULL, "1 (one table) or 3 (per-colour tables)", NULL},
    {"sigma_px", (getter)calib_get_sigma, NULL, "lobe width sigma, px", NULL},
    {"z_mm", (getter)calib_get_z_mm, NULL, "the samples' z, mm (float32 copy)", NULL},
    {"theta_deg", (getter)calib_get_theta_deg, NULL, "the samples' unwrapped theta, degrees (depth table)", NULL},
    {"p_px", (getter)calib_get_p_px, NULL, "the samples' p, px (depth table)", NULL},
    {"suggested", (getter)calib_get_suggested, NULL, "the table's suggested Processor options", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyMethodDef calib_methods[] = {
    {"from_bytes", (PyCFunction)(void (*)(void))calib_from_bytes, METH_VARARGS | METH_KEYWORDS | METH_CLASS,
     "from_bytes(data, name='<bytes>'): a calibration from text or blob bytes"},
    {"z", (PyCFunction)calib_z, METH_O, "z(theta_deg): z in mm for a measured theta in [0, 180), NaN outside"},
    {"to_text", (PyCFunction)calib_to_text, METH_NOARGS, "the table in the text format"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject CalibType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "dhpsf.Calibration",
    .tp_basicsize = sizeof(CalibObject),
    .tp_dealloc = (destructor)calib_dealloc,
    .tp_repr = (reprfunc)calib_repr,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Calibration(path): a calibration table, text (docs/calibration.md) or blob "
              "(docs/calibration-blob.md).\nErrors: OSError for the file, CalibrationError (a ValueError) "
              "naming the file and line.",
    .tp_methods = calib_methods,
    .tp_getset = calib_getset,
    .tp_new = calib_new,
};

/* ==================================================================== Result */

typedef struct {
    PyObject_HEAD
    PyObject *depth, *confidence, *restored, *tiles, *sigma;
} ResultObject;

static void result_dealloc(ResultObject *self)
{
    Py_XDECREF(self->depth);
    Py_XDECREF(self->confidence);
    Py_XDECREF(self->restored);
    Py_XDECREF(self->tiles);
    Py_XDECREF(self->sigma);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyMemberDef result_members[] = {
    {"depth", T_OBJECT, offsetof(ResultObject, depth), READONLY, "float32 H x W, mm, NaN = invalid"},
    {"confidence", T_OBJECT, offsetof(ResultObject, confidence), READONLY,
     "float32 H x W, the tiles' confidence interpolated like depth"},
    {"restored", T_OBJECT, offsetof(ResultObject, restored), READONLY,
     "float32 H x W (x 3), the input's units; None with depth_only"},
    {"tiles", T_OBJECT, offsetof(ResultObject, tiles), READONLY,
     "the depth grid: structured array (rows x cols) of theta, p, confidence, z, valid, sigma"},
    {"sigma", T_OBJECT, offsetof(ResultObject, sigma), READONLY,
     "float32 H x W, mm: each pixel's 1-sigma depth error bar, NaN exactly where depth is NaN"},
    {NULL, 0, 0, 0, NULL}};

static PyTypeObject ResultType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "dhpsf.Result",
    .tp_basicsize = sizeof(ResultObject),
    .tp_dealloc = (destructor)result_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "What Processor.process returns: depth, confidence, restored, tiles, sigma.",
    .tp_members = result_members,
};

/* ================================================================= Processor */

typedef struct {
    PyObject_HEAD
    CalibObject *cal;
    void *ws;
    size_t ws_size;
    dhpsf_ctx *ctx;
    dhpsf_config cfg; /* resolved */
    dhpsf_threads *pool;
    PyThread_type_lock lock;
    int width, height, channels;
    int cfa; /* dhpsf_cfa of a Bayer mosaic input, DHPSF_CFA_NONE otherwise */
    dhpsf_grid grid;
} ProcObject;

static PyTypeObject ProcType;

/* The Python spelling of a dhpsf_config member (dhpsf_problem.field). */
static const char *keyword_of(const char *field)
{
    static const char *const map[][2] = {
        {"tile_w", "tile/tile_w"}, {"tile_h", "tile/tile_h"}, {"annulus_lo_px", "annulus"},
        {"annulus_hi_px", "annulus"}, {"smooth_px", "smooth"}, {"wiener_snr", "snr"},
        {"workers", "threads"}, {"planes", "channels"}, {"width", "width"}};
    size_t i;
    for (i = 0; field && i < sizeof map / sizeof map[0]; i++)
        if (strcmp(map[i][0], field) == 0) return map[i][1];
    return field ? field : "?";
}

/* Pops the option `kw` (or its alias, the dhpsf_config member's name) from
 * opts: a new reference, NULL when absent or None (then *err stays 0). */
static PyObject *take(PyObject *opts, const char *kw, const char *alias, int *err)
{
    PyObject *a = NULL, *b = NULL;
    if (opts == NULL) return NULL;
    a = PyDict_GetItemString(opts, kw);
    if (alias) b = PyDict_GetItemString(opts, alias);
    if (a != NULL && b != NULL) {
        PyErr_Format(PyExc_TypeError, "give %s or %s, not both", kw, alias);
        *err = 1;
        return NULL;
    }
    if (a != NULL) {
        Py_INCREF(a);
        PyDict_DelItemString(opts, kw);
    } else if (b != NULL) {
        a = b;
        Py_INCREF(a);
        PyDict_DelItemString(opts, alias);
    }
    if (a == Py_None) {
        Py_DECREF(a);
        return NULL;
    }
    return a;
}

/* An int option in [lo, hi]; 0 = absent. */
static int opt_int(PyObject *opts, const char *kw, const char *alias, long lo, long hi, const char *want, int *out)
{
    int err = 0;
    long v;
    PyObject *o = take(opts, kw, alias, &err);
    if (err) return -1;
    if (o == NULL) return 0;
    if (PyBool_Check(o) || !PyLong_Check(o)) {
        PyErr_Format(PyExc_TypeError, "%s must be an int (%s), not %.100s", kw, want, Py_TYPE(o)->tp_name);
        Py_DECREF(o);
        return -1;
    }
    v = PyLong_AsLong(o);
    Py_DECREF(o);
    if (v == -1 && PyErr_Occurred()) {
        PyErr_Clear();
        v = hi + 1;
    }
    if (v < lo || v > hi) {
        PyErr_Format(PyExc_ValueError, "%s=%ld: must be %s", kw, v, want);
        return -1;
    }
    *out = (int)v;
    return 0;
}

/* ValueError "KW=VALUE: must be ..." with a real VALUE (PyErr_Format has no %g). */
static int bad_real(const char *kw, double v, const char *want)
{
    char buf[192];
    snprintf(buf, sizeof buf, "%s=%.9g: must be %s", kw, v, want);
    PyErr_SetString(PyExc_ValueError, buf);
    return -1;
}

/* A real option in (0, hi] (0 would mean "default" to the core). */
static int opt_real(PyObject *opts, const char *kw, const char *alias, double hi, float *out)
{
    int err = 0;
    double v;
    PyObject *o = take(opts, kw, alias, &err);
    if (err) return -1;
    if (o == NULL) return 0;
    if (PyBool_Check(o) || !(PyFloat_Check(o) || PyLong_Check(o))) {
        PyErr_Format(PyExc_TypeError, "%s must be a number, not %.100s", kw, Py_TYPE(o)->tp_name);
        Py_DECREF(o);
        return -1;
    }
    v = PyFloat_AsDouble(o);
    Py_DECREF(o);
    if (v == -1.0 && PyErr_Occurred()) return -1;
    if (!(v >= 1.1754943508222875e-38 && v <= hi)) {
        char want[64];
        snprintf(want, sizeof want, "a number in (0, %g]", hi);
        return bad_real(kw, v, want);
    }
    *out = (float)v;
    return 0;
}

/* A validity threshold: a number as opt_real, or "none" (the CLI's word:
 * no such test, stored negative). */
static int opt_gate(PyObject *opts, const char *kw, double hi, float *out)
{
    PyObject *o = PyDict_GetItemString(opts, kw);
    if (o && PyUnicode_Check(o) && PyUnicode_CompareWithASCIIString(o, "none") == 0) {
        *out = -1.0f;
        return PyDict_DelItemString(opts, kw);
    }
    return opt_real(opts, kw, NULL, hi, out);
}

/* Reads every processing option into cfg (only what is given; 0 = default),
 * threads and the Bayer pattern; opts is a dict the options are popped from. */
static int parse_options(PyObject *opts, dhpsf_config *cfg, int *threads, int *cfa)
{
    int err = 0, tile = 0;
    PyObject *o;
    if (opt_int(opts, "tile", NULL, 32, 1024, "a power of two in 32..1024", &tile) < 0) return -1;
    if (tile & (tile - 1)) return PyErr_Format(PyExc_ValueError, "tile=%d: must be a power of two in 32..1024", tile), -1;
    cfg->tile_w = cfg->tile_h = tile;
    if (tile && (PyDict_GetItemString(opts, "tile_w") || PyDict_GetItemString(opts, "tile_h")))
        return PyErr_SetString(PyExc_TypeError, "give tile or tile_w/tile_h, not both"), -1;
    if (opt_int(opts, "tile_w", NULL, 32, 1024, "a power of two in 32..1024", &cfg->tile_w) < 0 ||
        opt_int(opts, "tile_h", NULL, 32, 1024, "a power of two in 32..1024", &cfg->tile_h) < 0)
        return -1;
    if ((cfg->tile_w & (cfg->tile_w - 1)) || (cfg->tile_h & (cfg->tile_h - 1)))
        return PyErr_Format(PyExc_ValueError, "tile_w=%d, tile_h=%d: each must be a power of two in 32..1024",
                            cfg->tile_w, cfg->tile_h), -1;
    if (opt_int(opts, "q", NULL, 1, 8, "an integer in 1..8", &cfg->q) < 0 ||
        opt_int(opts, "restore_q", NULL, 2, 8, "an integer in 2..8 dividing q", &cfg->restore_q) < 0 ||
        opt_int(opts, "median", NULL, 1, 5, "1, 3 or 5", &cfg->median) < 0 ||
        opt_real(opts, "smooth", "smooth_px", 64, &cfg->smooth_px) < 0 ||
        opt_real(opts, "wiener_sigma", NULL, 1e4, &cfg->wiener_sigma) < 0 ||
        opt_real(opts, "snr", "wiener_snr", 1e6, &cfg->wiener_snr) < 0 ||
        opt_gate(opts, "conf_min", 1e6, &cfg->conf_min) < 0 || opt_gate(opts, "tex_min", 100, &cfg->tex_min) < 0 ||
        opt_gate(opts, "max_sigma", 1e6, &cfg->max_sigma_mm) < 0 ||
        opt_int(opts, "threads", "workers", 1, DHPSF_MAX_WORKERS, "an integer in 1..64", threads) < 0)
        return -1;
    if (cfg->median && cfg->median % 2 == 0)
        return PyErr_Format(PyExc_ValueError, "median=%d: must be 1, 3 or 5", cfg->median), -1;
    /* annulus=(lo, hi), or the two members */
    o = take(opts, "annulus", NULL, &err);
    if (err) return -1;
    if (o != NULL) {
        double lo, hi;
        PyObject *seq;
        if (PyDict_GetItemString(opts, "annulus_lo_px") || PyDict_GetItemString(opts, "annulus_hi_px")) {
            Py_DECREF(o);
            return PyErr_SetString(PyExc_TypeError, "give annulus or annulus_lo_px/annulus_hi_px, not both"), -1;
        }
        seq = PySequence_Fast(o, "annulus must be a pair (lo, hi) of numbers");
        Py_DECREF(o);
        if (seq == NULL) return -1;
        if (PySequence_Fast_GET_SIZE(seq) != 2) {
            Py_DECREF(seq);
            return PyErr_SetString(PyExc_TypeError, "annulus must be a pair (lo, hi) of numbers"), -1;
        }
        lo = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, 0));
        hi = PyErr_Occurred() ? 0 : PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, 1));
        Py_DECREF(seq);
        if (PyErr_Occurred()) return -1;
        if (!(lo > 0 && lo < hi && hi <= 512)) {
            char buf[160];
            snprintf(buf, sizeof buf, "annulus=(%.9g, %.9g): must be (lo, hi) with 0 < lo < hi <= 512", lo, hi);
            PyErr_SetString(PyExc_ValueError, buf);
            return -1;
        }
        cfg->annulus_lo_px = (float)lo;
        cfg->annulus_hi_px = (float)hi;
    } else {
        if (opt_real(opts, "annulus_lo_px", NULL, 512, &cfg->annulus_lo_px) < 0 ||
            opt_real(opts, "annulus_hi_px", NULL, 512, &cfg->annulus_hi_px) < 0)
            return -1;
        if ((cfg->annulus_lo_px > 0) != (cfg->annulus_hi_px > 0) ||
            (cfg->annulus_hi_px > 0 && !(cfg->annulus_lo_px < cfg->annulus_hi_px)))
            return PyErr_SetString(PyExc_ValueError,
                                   "annulus_lo_px and annulus_hi_px: give both, with 0 < lo < hi <= 512"), -1;
    }
    o = take(opts, "peak", NULL, &err);
    if (err) return -1;
    if (o != NULL) {
        const char *s = PyUnicode_Check(o) ? PyUnicode_AsUTF8(o) : NULL;
        if (s == NULL) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_TypeError, "peak must be 'fit' or 'cog', not %.100s", Py_TYPE(o)->tp_name);
            Py_DECREF(o);
            return -1;
        }
        if (strcmp(s, "fit") == 0) cfg->peak = DHPSF_PEAK_FIT;
        else if (strcmp(s, "cog") == 0) cfg->peak = DHPSF_PEAK_COG;
        else {
            PyErr_Format(PyExc_ValueError, "peak=%R: must be 'fit' or 'cog'", o);
            Py_DECREF(o);
            return -1;
        }
        Py_DECREF(o);
    }
    o = take(opts, "depth_only", NULL, &err);
    if (err) return -1;
    if (o != NULL) {
        int t = PyObject_IsTrue(o);
        Py_DECREF(o);
        if (t < 0) return -1;
        cfg->depth_only = t;
    }
    o = take(opts, "bayer", NULL, &err);
    if (err) return -1;
    if (o != NULL) {
        const char *s = PyUnicode_Check(o) ? PyUnicode_AsUTF8(o) : NULL;
        if (s == NULL) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_TypeError, "bayer must be 'RGGB', 'GRBG', 'GBRG' or 'BGGR', not %.100s",
                             Py_TYPE(o)->tp_name);
            Py_DECREF(o);
            return -1;
        }
        *cfa = (int)dhpsf_pixfmt_cfa_from_name(s);
        if (*cfa == DHPSF_CFA_NONE) {
            PyErr_Format(PyExc_ValueError, "bayer=%R: must be 'RGGB', 'GRBG', 'GBRG' or 'BGGR'", o);
            Py_DECREF(o);
            return -1;
        }
        Py_DECREF(o);
    }
    if (PyDict_Size(opts) > 0) {
        PyObject *key = NULL, *val;
        Py_ssize_t pos = 0;
        PyDict_Next(opts, &pos, &key, &val);
        return PyErr_Format(PyExc_TypeError, "unknown option %R (see help(dhpsf.Processor))", key), -1;
    }
    return 0;
}

/* Positional or keyword argument i of names (popped from opts). */
static PyObject *arg_at(PyObject *args, PyObject *opts, int i, const char *name)
{
    PyObject *v = PyDict_GetItemString(opts, name);
    if (i < PyTuple_GET_SIZE(args)) {
        if (v != NULL) return PyErr_Format(PyExc_TypeError, "Processor() got %s twice", name), NULL;
        return Py_NewRef(PyTuple_GET_ITEM(args, i));
    }
    if (v == NULL) return NULL;
    Py_INCREF(v);
    PyDict_DelItemString(opts, name);
    return v;
}

static int as_int(PyObject *o, const char *name, int *out)
{
    long v;
    if (PyBool_Check(o) || !PyLong_Check(o)) {
        PyErr_Format(PyExc_TypeError, "%s must be an int, not %.100s", name, Py_TYPE(o)->tp_name);
        return -1;
    }
    v = PyLong_AsLong(o);
    if (v == -1 && PyErr_Occurred()) return -1;
    if (v < 1 || v > (1 << 20)) {
        PyErr_Format(PyExc_ValueError, "%s=%ld: must be in 1..%d", name, v, 1 << 20);
        return -1;
    }
    *out = (int)v;
    return 0;
}

static void proc_release(ProcObject *self)
{
    free(self->ws);
    self->ws = NULL;
    self->ctx = NULL;
    dhpsf_threads_destroy(self->pool);
    self->pool = NULL;
}

static PyObject *proc_new(PyTypeObject *type, PyObject *args, PyObject *kwds)
{
    PyObject *opts, *cal = NULL, *w = NULL, *h = NULL, *ch = NULL;
    ProcObject *self = NULL;
    dhpsf_config cfg;
    dhpsf_problem why;
    dhpsf_err e;
    int threads = 0, cfa = DHPSF_CFA_NONE, width, height, channels;
    size_t size;
    void *ws = NULL;

    if (PyTuple_GET_SIZE(args) > 4)
        return PyErr_Format(PyExc_TypeError,
                            "Processor(calibration, width, height, channels=None, **options): options are keywords");
    opts = kwds ? PyDict_Copy(kwds) : PyDict_New();
    if (opts == NULL) return NULL;
    memset(&cfg, 0, sizeof cfg);
    cal = arg_at(args, opts, 0, "calibration");
    if (cal == NULL && !PyErr_Occurred()) goto missing;
    if (cal == NULL) goto fail;
    w = arg_at(args, opts, 1, "width");
    if (w == NULL && !PyErr_Occurred()) goto missing;
    if (w == NULL) goto fail;
    h = arg_at(args, opts, 2, "height");
    if (h == NULL && !PyErr_Occurred()) goto missing;
    if (h == NULL) goto fail;
    ch = arg_at(args, opts, 3, "channels");
    if (ch == NULL && PyErr_Occurred()) goto fail;
    if (ch == NULL) ch = arg_at(args, opts, 99, "planes");
    if (ch == NULL && PyErr_Occurred()) goto fail;
    if (!PyObject_TypeCheck(cal, &CalibType)) {
        PyErr_Format(PyExc_TypeError, "calibration must be a dhpsf.Calibration, not %.100s", Py_TYPE(cal)->tp_name);
        goto fail;
    }
    if (as_int(w, "width", &width) < 0 || as_int(h, "height", &height) < 0) goto fail;
    if (parse_options(opts, &cfg, &threads, &cfa) < 0) goto fail;
    channels = cfa != DHPSF_CFA_NONE ? 3 : 1; /* a mosaic is demosaiced to RGB, as dhpsf --bayer */
    if (ch != NULL && ch != Py_None) {
        if (PyBool_Check(ch) || !PyLong_Check(ch)) {
            PyErr_Format(PyExc_TypeError, "channels must be 1 or 3, not %.100s", Py_TYPE(ch)->tp_name);
            goto fail;
        }
        channels = (int)PyLong_AsLong(ch);
        if (channels != 1 && channels != 3) {
            if (!PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "channels=%R: must be 1 or 3", ch);
            else {
                PyErr_Clear();
                PyErr_Format(PyExc_ValueError, "channels=%R: must be 1 or 3", ch);
            }
            goto fail;
        }
    }

    self = (ProcObject *)type->tp_alloc(type, 0);
    if (self == NULL) goto fail;
    self->cal = (CalibObject *)Py_NewRef(cal);
    self->width = width;
    self->height = height;
    self->channels = channels;
    self->cfa = cfa;
    self->lock = PyThread_allocate_lock();
    if (self->lock == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    self->pool = dhpsf_threads_create(threads);
    if (self->pool == NULL) {
        PyErr_Format(PyExc_RuntimeError, "cannot start %d worker threads",
                     threads ? threads : dhpsf_threads_online_cores());
        goto fail;
    }
    cfg.width = width;
    cfg.planes = channels;
    cfg.workers = dhpsf_threads_workers(self->pool);
    memset(&why, 0, sizeof why);
    e = dhpsf_config_check(&cfg, &self->cal->buf->cal, &why);
    if (e == DHPSF_OK) e = dhpsf_config_resolve(&cfg, &self->cal->buf->cal);
    if (e == DHPSF_ERR_FRAME_SIZE) {
        dhpsf_config r = cfg;
        r.width = 1 << 20; /* the tile the width is compared with */
        (void)dhpsf_config_resolve(&r, &self->cal->buf->cal);
        PyErr_Format(PyExc_ValueError, "frame width %d is smaller than the %dx%d tile (choose a smaller tile)", width,
                     r.tile_w, r.tile_h);
        goto fail;
    }
    if (e != DHPSF_OK && why.calib) {
        PyErr_Format(PyExc_ValueError, "calibration rejected: %s must be %s (%s)", why.field ? why.field : "?",
                     why.rule ? why.rule : "valid", dhpsf_strerror(e));
        goto fail;
    }
    if (e != DHPSF_OK) {
        PyErr_Format(PyExc_ValueError, "%s%s: %s must be %s", keyword_of(why.field),
                     why.defaulted ? " (not given: the default from the calibration)" : "",
                     why.field ? why.field : "?", why.rule ? why.rule : "valid");
        goto fail;
    }
    if (height < cfg.tile_h) {
        PyErr_Format(PyExc_ValueError, "frame %dx%d is smaller than the %dx%d tile (choose a smaller tile)", width,
                     height, cfg.tile_w, cfg.tile_h);
        goto fail;
    }
    size = dhpsf_workspace_size(&cfg, &self->cal->buf->cal);
    if (size == 0) {
        PyErr_SetString(PyExc_ValueError, "no workspace size for this configuration");
        goto fail;
    }
    if (posix_memalign(&ws, DHPSF_WORKSPACE_ALIGN, size) != 0) {
        PyErr_Format(PyExc_MemoryError, "cannot allocate %zu bytes of workspace", size);
        goto fail;
    }
    self->ws = ws;
    self->ws_size = size;
    e = dhpsf_init(ws, size, &cfg, &self->cal->buf->cal, &self->ctx);
    if (e == DHPSF_OK && cfg.workers > 1) e = dhpsf_set_runner(self->ctx, dhpsf_threads_run, self->pool);
    if (e == DHPSF_OK) e = dhpsf_grid_for(self->ctx, height, &self->grid);
    if (e != DHPSF_OK) {
        PyErr_Format(PyExc_RuntimeError, "dhpsf_init: %s", dhpsf_strerror(e));
        goto fail;
    }
    self->cfg = *dhpsf_get_config(self->ctx);
    Py_DECREF(opts);
    Py_DECREF(cal);
    Py_DECREF(w);
    Py_DECREF(h);
    Py_XDECREF(ch);
    return (PyObject *)self;
missing:
    PyErr_SetString(PyExc_TypeError, "Processor(calibration, width, height, channels=None, **options): "
                                     "calibration, width and height are required");
fail:
    Py_DECREF(opts);
    Py_XDECREF(cal);
    Py_XDECREF(w);
    Py_XDECREF(h);
    Py_XDECREF(ch);
    Py_XDECREF(self);
    return NULL;
}

static void proc_dealloc(ProcObject *self)
{
    proc_release(self);
    if (self->lock) PyThread_free_lock(self->lock);
    Py_XDECREF(self->cal);
    Py_TYPE(self)->tp_free((PyObject *)self);
}

/* ------------------------------------------------------------- the sink */

typedef struct {
    float *depth, *conf, *sigma, *restored; /* C-contiguous arrays: H x W each, restored (x planes) */
    int width, height, planes;
    dhpsf_tile *tiles;
    int cols, rows;
    int overflow;
} sink_bufs;

static void sink_row(void *user, dhpsf_row_kind kind, int plane, int y, const float *data, int width)
{
    sink_bufs *s = user;
    size_t w = (size_t)s->width;
    if (y < 0 || y >= s->height || width != s->width) {
        s->overflow = 1;
        return;
    }
    if (kind == DHPSF_ROW_DEPTH && s->depth) {
        memcpy(s->depth + (size_t)y * w, data, w * sizeof *data);
    } else if (kind == DHPSF_ROW_CONF && s->conf) {
        memcpy(s->conf + (size_t)y * w, data, w * sizeof *data);
    } else if (kind == DHPSF_ROW_SIGMA && s->sigma) {
        memcpy(s->sigma + (size_t)y * w, data, w * sizeof *data);
    } else if (kind == DHPSF_ROW_RESTORED && s->restored) {
        size_t x, np = (size_t)s->planes;
        float *row = s->restored + (size_t)y * w * np;
        if (plane < 0 || plane >= s->planes) {
            s->overflow = 1;
            return;
        }
        if (np == 1) memcpy(row, data, w * sizeof *data);
        else
            for (x = 0; x < w; x++) row[x * np + (size_t)plane] = data[x];
    }
}

static void sink_tiles(void *user, int grid_row, const dhpsf_tile *tiles, int grid_cols)
{
    sink_bufs *s = user;
    if (grid_row < 0 || grid_row >= s->rows || grid_cols != s->cols) {
        s->overflow = 1;
        return;
    }
    memcpy(s->tiles + (size_t)grid_row * (size_t)s->cols, tiles, (size_t)grid_cols * sizeof *tiles);
}

/* ------------------------------------------------------------- frames */

static const char *dtype_name(PyArrayObject *a)
{
    static char buf[64];
    PyObject *s = PyObject_Str((PyObject *)PyArray_DESCR(a));
    const char *c = s ? PyUnicode_AsUTF8(s) : NULL;
    snprintf(buf, sizeof buf, "%s", c ? c : "?");
    Py_XDECREF(s);
    PyErr_Clear();
    return buf;
}

/*
 * Describes frame `a` as a band for the processor, in place, or raises.
 * Bayer frames are checked here and converted by demosaic() instead.
 */
static int frame_band(ProcObject *self, PyArrayObject *a, dhpsf_band *band)
{
    int nd = PyArray_NDIM(a), type = PyArray_TYPE(a), planes, c;
    const npy_intp *dims = PyArray_DIMS(a), *st = PyArray_STRIDES(a);
    npy_intp is = PyArray_ITEMSIZE(a);
    const char *layout = self->cfa ? "an H x W Bayer mosaic" : (self->channels == 3 ? "H x W x 3" : "H x W");

    if (!PyArray_ISNOTSWAPPED(a) ||
        (type != NPY_UINT8 && type != NPY_UINT16 && (type != NPY_FLOAT32 || self->cfa))) {
        PyErr_Format(PyExc_TypeError, "frame dtype must be %s in the machine's byte order, not %s",
                     self->cfa ? "uint8 or uint16 (a Bayer mosaic)" : "uint8, uint16 or float32", dtype_name(a));
        return -1;
    }
    if (nd == 2) planes = 1;
    else if (nd == 3 && (dims[2] == 1 || dims[2] == 3)) planes = (int)dims[2];
    else {
        PyErr_Format(PyExc_ValueError, "frame must be %s, not a %d-dimensional array%s", layout, nd,
                     nd == 3 ? " with that many channels" : "");
        return -1;
    }
    if (self->cfa ? planes != 1 : planes != self->channels) {
        PyErr_Format(PyExc_ValueError, "frame has %d channel%s; this processor takes %s", planes,
                     planes == 1 ? "" : "s", layout);
        return -1;
    }
    if (dims[0] != self->height || dims[1] != self->width) {
        if (dims[0] < self->cfg.tile_h || dims[1] < self->cfg.tile_w)
            PyErr_Format(PyExc_ValueError, "frame %zdx%zd (W x H) is smaller than the %dx%d tile", (Py_ssize_t)dims[1],
                         (Py_ssize_t)dims[0], self->cfg.tile_w, self->cfg.tile_h);
        else
            PyErr_Format(PyExc_ValueError, "frame is %zdx%zd (W x H); this processor was made for %dx%d",
                         (Py_ssize_t)dims[1], (Py_ssize_t)dims[0], self->width, self->height);
        return -1;
    }
    /* What a band can say: rows and pixels forward, whole samples apart, aligned. */
    /* What a band can say: pixels and rows forward by whole aligned samples, a
     * row at least one row's span after the previous (row-major order); the
     * planes anywhere (a channel axis may even run backwards). */
    if (st[0] <= 0 || st[1] <= 0 || st[0] % is != 0 || st[1] % is != 0 || !PyArray_ISALIGNED(a) ||
        (nd == 3 && planes == 3 && st[2] % is != 0) || (self->cfa && st[1] != is) ||
        (dims[0] > 1 && st[0] < (dims[1] - 1) * st[1] + is)) {
        PyErr_Format(PyExc_ValueError,
                     "frame strides (%zd, %zd%s) cannot be read in place: %s must advance by whole, "
                     "positive, aligned samples, rows at least a row apart (row-major); pass "
                     "np.ascontiguousarray(frame)",
                     (Py_ssize_t)st[0], (Py_ssize_t)st[1], nd == 3 ? ", ..." : "",
                     self->cfa ? "rows and the mosaic's pixels (contiguous)" : "rows and pixels");
        return -1;
    }
    memset(band, 0, sizeof *band);
    band->width = self->width;
    band->rows = self->height;
    band->planes = planes;
    band->type = type == NPY_UINT8 ? DHPSF_SAMPLE_U8 : type == NPY_UINT16 ? DHPSF_SAMPLE_U16 : DHPSF_SAMPLE_F32;
    for (c = 0; c < planes; c++)
        band->plane[c] = (const char *)PyArray_DATA(a) + (nd == 3 ? (npy_intp)c * st[2] : 0);
    band->pixel_stride = (size_t)(st[1] / is);
    band->row_stride = (size_t)st[0];
    return 0;
}

static int host_is_le(void)
{
    const uint16_t one = 1;
    return *(const unsigned char *)&one == 1;
}

/*
 * The mosaic described by *band (one plane, U8 or U16) to `planes` planes of
 * the same sample type in out (planes x H x W, planar), through the core's
 * integer converters band by band, as `dhpsf --bayer` does; *band then
 * describes out. Runs without the GIL. Returns a dhpsf_err.
 */
static dhpsf_err demosaic(int cfa, int planes, dhpsf_band *band, void *out, uint16_t *scratch, void *le)
{
    const int w = band->width, h = band->rows, u8 = band->type == DHPSF_SAMPLE_U8;
    const size_t sw = (size_t)w, plane_n = sw * (size_t)h, bytes = u8 ? 1 : 2;
    dhpsf_pixfmt_image img;
    int y, c;
    img.fourcc = dhpsf_pixfmt_bayer_fourcc((dhpsf_cfa)cfa, u8 ? 8 : 16, 0);
    img.width = w;
    img.height = h;
    img.data = band->plane[0];
    img.stride = band->row_stride;
    img.size = (size_t)(h - 1) * band->row_stride + sw * bytes;
    if (le != NULL) { /* a big-endian host: the converters read V4L2's little-endian 16-bit */
        size_t i;
        int r;
        unsigned char *d = le;
        for (r = 0; r < h; r++)
            for (i = 0; i < sw; i++) {
                uint16_t v = ((const uint16_t *)((const char *)band->plane[0] + (size_t)r * band->row_stride))[i];
                d[((size_t)r * sw + i) * 2] = (unsigned char)(v & 255u);
                d[((size_t)r * sw + i) * 2 + 1] = (unsigned char)(v >> 8);
            }
        img.data = le;
        img.stride = sw * 2;
        img.size = plane_n * 2;
    }
    for (y = 0; y < h; y += BAYER_BAND) {
        const int rows = h - y < BAYER_BAND ? h - y : BAYER_BAND;
        uint16_t *o[3] = {scratch, scratch + sw * BAYER_BAND, scratch + 2 * sw * BAYER_BAND};
        size_t i, n = (size_t)rows * sw;
        dhpsf_err e = dhpsf_pixfmt_convert_band_u16(&img, planes, y, rows, o, sw, NULL);
        if (e != DHPSF_OK) return e;
        for (c = 0; c < planes; c++) {
            if (u8) {
                uint8_t *d = (uint8_t *)out + (size_t)c * plane_n + (size_t)y * sw;
                for (i = 0; i < n; i++) d[i] = (uint8_t)(o[c][i] > 255 ? 255 : o[c][i]);
            } else {
                memcpy((uint16_t *)out + (size_t)c * plane_n + (size_t)y * sw, o[c], n * 2);
            }
        }
    }
    band->planes = planes;
    for (c = 0; c < 3; c++) band->plane[c] = c < planes ? (const char *)out + (size_t)c * plane_n * bytes : NULL;
    band->pixel_stride = 1;
    band->row_stride = sw * bytes;
    return DHPSF_OK;
}

static PyObject *raise_process_error(dhpsf_err e)
{
    switch (e) {
    case DHPSF_ERR_SAMPLE:
        return PyErr_Format(PyExc_ValueError, "frame holds a NaN or infinite sample (%s)", dhpsf_strerror(e));
    case DHPSF_ERR_FORMAT:
        return PyErr_Format(PyExc_TypeError, "frame format refused: %s", dhpsf_strerror(e));
    case DHPSF_ERR_ARG:
        return PyErr_Format(PyExc_ValueError, "frame refused (strides beyond one object?): %s", dhpsf_strerror(e));
    case DHPSF_ERR_FRAME_SIZE:
        return PyErr_Format(PyExc_ValueError, "frame size refused: %s", dhpsf_strerror(e));
    default:
        return PyErr_Format(PyExc_RuntimeError, "processing failed: %s", dhpsf_strerror(e));
    }
}

/* The tile grid as a structured array (rows x cols). */
static PyObject *tiles_array(const dhpsf_tile *t, int rows, int cols)
{
    npy_intp dims[2] = {rows, cols};
    PyObject *a;
    char *p;
    size_t i, n = (size_t)rows * (size_t)cols;
    Py_INCREF(tile_descr);
    a = PyArray_NewFromDescr(&PyArray_Type, tile_descr, 2, dims, NULL, NULL, 0, NULL);
    if (a == NULL) return NULL;
    p = PyArray_DATA((PyArrayObject *)a);
    for (i = 0; i < n; i++, p += 21) {
        memcpy(p, &t[i].theta_deg, 4);
        memcpy(p + 4, &t[i].p_px, 4);
        memcpy(p + 8, &t[i].conf, 4);
        memcpy(p + 12, &t[i].z_mm, 4);
        p[16] = t[i].valid ? 1 : 0;
        memcpy(p + 17, &t[i].sigma_mm, 4);
    }
    return a;
}

static PyObject *proc_process_array(ProcObject *self, PyArrayObject *a)
{
    dhpsf_band band;
    sink_bufs sb;
    dhpsf_sink sink;
    dhpsf_err e;
    PyArrayObject *depth = NULL, *conf = NULL, *sigma = NULL, *restored = NULL;
    PyObject *tiles = NULL;
    ResultObject *res = NULL;
    dhpsf_tile *tbuf = NULL;
    void *demo = NULL, *le = NULL;
    uint16_t *scratch = NULL;
    npy_intp d2[2] = {self->height, self->width}, d3[3] = {self->height, self->width, 3};
    const size_t npix = (size_t)self->width * (size_t)self->height;

    if (frame_band(self, a, &band) < 0) return NULL;
    depth = (PyArrayObject *)PyArray_EMPTY(2, d2, NPY_FLOAT32, 0);
    conf = (PyArrayObject *)PyArray_EMPTY(2, d2, NPY_FLOAT32, 0);
    sigma = (PyArrayObject *)PyArray_EMPTY(2, d2, NPY_FLOAT32, 0);
    if (!self->cfg.depth_only)
        restored = (PyArrayObject *)PyArray_EMPTY(self->channels == 3 ? 3 : 2, self->channels == 3 ? d3 : d2,
                                                  NPY_FLOAT32, 0);
    tbuf = malloc(((size_t)self->grid.rows * (size_t)self->grid.cols + 1) * sizeof *tbuf);
    if (self->cfa) {
        size_t bytes = band.type == DHPSF_SAMPLE_U8 ? 1 : 2;
        demo = malloc(npix * (size_t)self->channels * bytes);
        scratch = malloc((size_t)self->width * BAYER_BAND * 3 * sizeof *scratch);
        if (bytes == 2 && !host_is_le()) le = malloc(npix * 2);
    }
    if (depth == NULL || conf == NULL || sigma == NULL || (!self->cfg.depth_only && restored == NULL) || tbuf == NULL ||
        (self->cfa && (demo == NULL || scratch == NULL || (band.type == DHPSF_SAMPLE_U16 && !host_is_le() && !le)))) {
        if (!PyErr_Occurred()) PyErr_NoMemory();
        goto out;
    }
    memset(&sb, 0, sizeof sb);
    sb.depth = PyArray_DATA(depth);
    sb.conf = PyArray_DATA(conf);
    sb.sigma = PyArray_DATA(sigma);
    sb.restored = restored ? PyArray_DATA(restored) : NULL;
    sb.width = self->width;
    sb.height = self->height;
    sb.planes = self->channels;
    sb.tiles = tbuf;
    sb.cols = self->grid.cols;
    sb.rows = self->grid.rows;
    sink.user = &sb;
    sink.row = sink_row;
    sink.tiles = sink_tiles;

    /* The frame stays referenced by the caller's argument for the call. */
    Py_BEGIN_ALLOW_THREADS
    PyThread_acquire_lock(self->lock, WAIT_LOCK);
    e = DHPSF_OK;
    if (self->cfa) e = demosaic(self->cfa, self->channels, &band, demo, scratch, le);
    if (e == DHPSF_OK) e = dhpsf_process_frame(self->ctx, &band, &sink);
    PyThread_release_lock(self->lock);
    Py_END_ALLOW_THREADS

    if (e != DHPSF_OK) {
        raise_process_error(e);
        goto out;
    }
    if (sb.overflow) {
        PyErr_SetString(PyExc_RuntimeError, "internal error: an output row did not fit the arrays");
        goto out;
    }
    tiles = tiles_array(tbuf, self->grid.rows, self->grid.cols);
    if (tiles == NULL) goto out;
    res = PyObject_New(ResultObject, &ResultType);
    if (res == NULL) goto out;
    res->depth = (PyObject *)depth;
    res->confidence = (PyObject *)conf;
    res->restored = restored ? (PyObject *)restored : Py_NewRef(Py_None);
    res->tiles = tiles;
    res->sigma = (PyObject *)sigma;
    depth = conf = sigma = restored = NULL;
    tiles = NULL;
out:
    Py_XDECREF(depth);
    Py_XDECREF(conf);
    Py_XDECREF(sigma);
    Py_XDECREF(restored);
    Py_XDECREF(tiles);
    free(tbuf);
    free(demo);
    free(scratch);
    free(le);
    return (PyObject *)res;
}

/* An ndarray as it is; anything else through np.asarray (lists and buffers). */
static PyArrayObject *as_array(PyObject *frame)
{
    if (PyArray_Check(frame)) return (PyArrayObject *)Py_NewRef(frame);
    return (PyArrayObject *)PyArray_FromAny(frame, NULL, 0, 0, 0, NULL);
}

static PyObject *proc_process(ProcObject *self, PyObject *args, PyObject *kwds)
{
    static char *kwlist[] = {"frame", NULL};
    PyObject *frame, *r;
    PyArrayObject *a;
    if (!PyArg_ParseTupleAndKeywords(args, kwds, "O:process", kwlist, &frame)) return NULL;
    a = as_array(frame);
    if (a == NULL) return NULL;
    r = proc_process_array(self, a);
    Py_DECREF(a);
    return r;
}

/* The resolved configuration, by Python option name. */
static PyObject *proc_get_config(ProcObject *self, void *c)
{
    const dhpsf_config *k = &self->cfg;
    (void)c;
    return Py_BuildValue("{s:i,s:i,s:i,s:i,s:(dd),s:d,s:d,s:d,s:i,s:d,s:d,s:d,s:s,s:O,s:i,s:i}", "tile_w", k->tile_w,
                         "tile_h", k->tile_h, "q", k->q, "restore_q", k->restore_q, "annulus",
                         (double)k->annulus_lo_px, (double)k->annulus_hi_px, "smooth", (double)k->smooth_px,
                         "wiener_sigma", (double)k->wiener_sigma, "snr", (double)k->wiener_snr, "median",
                         k->median, "conf_min", (double)k->conf_min, "tex_min", (double)k->tex_min, "max_sigma",
                         (double)k->max_sigma_mm, "peak",
                         k->peak == DHPSF_PEAK_COG ? "cog" : "fit", "depth_only",
                         k->depth_only ? Py_True : Py_False, "threads", k->workers, "channels", k->planes);
}

static PyObject *proc_get_grid(ProcObject *self, void *c)
{
    (void)c;
    return Py_BuildValue("(ii)", self->grid.rows, self->grid.cols);
}

static PyObject *proc_get_bayer(ProcObject *self, void *c)
{
    static const char *const names[] = {NULL, "RGGB", "GRBG", "GBRG", "BGGR"};
    (void)c;
    if (self->cfa <= 0 || self->cfa > 4) Py_RETURN_NONE;
    return PyUnicode_FromString(names[self->cfa]);
}

static PyMemberDef proc_members[] = {
    {"calibration", T_OBJECT, offsetof(ProcObject, cal), READONLY, "the Calibration"},
    {"width", T_INT, offsetof(ProcObject, width), READONLY, "frame width, px"},
    {"height", T_INT, offsetof(ProcObject, height), READONLY, "frame height, px"},
    {"channels", T_INT, offsetof(ProcObject, channels), READONLY, "planes processed: 1 or 3"},
    {"workspace_bytes", T_PYSSIZET, offsetof(ProcObject, ws_size), READONLY, "bytes of the C workspace"},
    {NULL, 0, 0, 0, NULL}};

static PyGetSetDef proc_getset[] = {
    {"config", (getter)proc_get_config, NULL, "the resolved options (defaults filled in)", NULL},
    {"grid", (getter)proc_get_grid, NULL, "(rows, cols) of the depth grid (Result.tiles' shape)", NULL},
    {"bayer", (getter)proc_get_bayer, NULL, "the Bayer pattern of the input mosaic, or None", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyMethodDef proc_methods[] = {
    {"process", (PyCFunction)(void (*)(void))proc_process, METH_VARARGS | METH_KEYWORDS,
     "process(frame) -> Result: frame is H x W (or H x W x 3) uint8, uint16 or float32, read in place; the GIL "
     "is released while it runs"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject ProcType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "dhpsf.Processor",
    .tp_basicsize = sizeof(ProcObject),
    .tp_dealloc = (destructor)proc_dealloc,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "Processor(calibration, width, height, channels=None, **options): one context and its workspace.\n"
              "Options (None or absent = the calibration's suggestion or the built-in default, as the dhpsf "
              "command line):\n"
              "  tile, tile_w, tile_h, q, restore_q, annulus=(lo, hi) (or annulus_lo_px, annulus_hi_px),\n"
              "  smooth (smooth_px), wiener_sigma, snr (wiener_snr), median, conf_min, tex_min, max_sigma (mm) (a number or 'none'), peak='fit'|'cog',\n"
              "  depth_only, threads (workers; default the online cores), bayer='RGGB'|'GRBG'|'GBRG'|'BGGR'.\n"
              "channels: 1 or 3 (default 1, or 3 with bayer). See docs/python.md.",
    .tp_methods = proc_methods,
    .tp_members = proc_members,
    .tp_getset = proc_getset,
    .tp_new = proc_new,
};

/* =================================================================== module */

static PyObject *mod_process(PyObject *mod, PyObject *args, PyObject *kwds)
{
    PyObject *frame, *cal, *calobj = NULL, *pargs = NULL, *pkw = NULL, *proc = NULL, *r = NULL;
    PyArrayObject *a = NULL;
    int planes;
    (void)mod;
    if (!PyArg_ParseTuple(args, "OO:process", &frame, &cal)) return NULL;
    a = as_array(frame);
    if (a == NULL) return NULL;
    if (PyObject_TypeCheck(cal, &CalibType)) calobj = Py_NewRef(cal);
    else if (PyUnicode_Check(cal) || PyBytes_Check(cal) || PyObject_HasAttrString(cal, "__fspath__"))
        calobj = PyObject_CallOneArg((PyObject *)&CalibType, cal);
    else
        PyErr_Format(PyExc_TypeError, "calibration must be a dhpsf.Calibration or a path, not %.100s",
                     Py_TYPE(cal)->tp_name);
    if (calobj == NULL) goto out;
    if (PyArray_NDIM(a) != 2 && PyArray_NDIM(a) != 3) {
        PyErr_Format(PyExc_ValueError, "frame must be H x W or H x W x 3, not a %d-dimensional array",
                     PyArray_NDIM(a));
        goto out;
    }
    planes = PyArray_NDIM(a) == 3 ? (int)PyArray_DIMS(a)[2] : 1;
    pkw = kwds ? PyDict_Copy(kwds) : PyDict_New();
    if (pkw == NULL) goto out;
    /* channels follow the frame, unless it is a mosaic (RGB by default, as dhpsf --bayer) */
    if (!PyDict_GetItemString(pkw, "channels") && !PyDict_GetItemString(pkw, "planes")) {
        PyObject *b = PyDict_GetItemString(pkw, "bayer");
        if (b == NULL || b == Py_None) {
            PyObject *v = PyLong_FromLong(planes);
            if (v == NULL || PyDict_SetItemString(pkw, "channels", v) < 0) {
                Py_XDECREF(v);
                goto out;
            }
            Py_DECREF(v);
        }
    }
    pargs = Py_BuildValue("(Onn)", calobj, (Py_ssize_t)PyArray_DIMS(a)[1], (Py_ssize_t)PyArray_DIMS(a)[0]);
    if (pargs == NULL) goto out;
    proc = PyObject_Call((PyObject *)&ProcType, pargs, pkw);
    if (proc == NULL) goto out;
    r = proc_process_array((ProcObject *)proc, a);
out:
    Py_XDECREF(a);
    Py_XDECREF(calobj);
    Py_XDECREF(pargs);
    Py_XDECREF(pkw);
    Py_XDECREF(proc);
    return r;
}

static PyMethodDef mod_methods[] = {
    {"process", (PyCFunction)(void (*)(void))mod_process, METH_VARARGS | METH_KEYWORDS,
     "process(frame, calibration, **options) -> Result: a Processor for this frame's size, used once. "
     "calibration: a Calibration or a path."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef dhpsf_module = {
    PyModuleDef_HEAD_INIT, "dhpsf",
    "Single-shot depth and image restoration for a double-helix PSF camera (the dhpsf C library). "
    "See docs/python.md.",
    -1, mod_methods, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit_dhpsf(void)
{
    PyObject *m, *spec;
    char version[32];
    import_array();
    if (PyType_Ready(&CalibType) < 0 || PyType_Ready(&ResultType) < 0 || PyType_Ready(&ProcType) < 0) return NULL;
    m = PyModule_Create(&dhpsf_module);
    if (m == NULL) return NULL;
    CalibrationError = PyErr_NewExceptionWithDoc(
        "dhpsf.CalibrationError",
        "A calibration that does not parse or validate (a ValueError). Attributes: filename, lineno (None when "
        "the error is not tied to a line), code (the dhpsf_err value), field (the rejected member, or None).",
        PyExc_ValueError, NULL);
    spec = Py_BuildValue("[(ss)(ss)(ss)(ss)(ss)(ss)]", "theta", "=f4", "p", "=f4", "confidence", "=f4", "z", "=f4",
                         "valid", "?", "sigma", "=f4");
    if (CalibrationError == NULL || spec == NULL || !PyArray_DescrConverter(spec, &tile_descr)) {
        Py_XDECREF(spec);
        Py_DECREF(m);
        return NULL;
    }
    Py_DECREF(spec);
    if (tile_descr->elsize != 21) {
        PyErr_SetString(PyExc_ImportError, "dhpsf: unexpected tile dtype layout");
        Py_DECREF(m);
        return NULL;
    }
    snprintf(version, sizeof version, "%d.%d.%d", DHPSF_VERSION_MAJOR, DHPSF_VERSION_MINOR, DHPSF_VERSION_PATCH);
    Py_INCREF(&CalibType);
    Py_INCREF(&ResultType);
    Py_INCREF(&ProcType);
    Py_INCREF(CalibrationError);
    Py_INCREF(tile_descr);
    if (PyModule_AddObject(m, "Calibration", (PyObject *)&CalibType) < 0 ||
        PyModule_AddObject(m, "Result", (PyObject *)&ResultType) < 0 ||
        PyModule_AddObject(m, "Processor", (PyObject *)&ProcType) < 0 ||
        PyModule_AddObject(m, "CalibrationError", CalibrationError) < 0 ||
        PyModule_AddObject(m, "tile_dtype", (PyObject *)tile_descr) < 0 ||
        PyModule_AddStringConstant(m, "__version__", version) < 0 ||
        PyModule_AddStringConstant(m, "arithmetic", dhpsf_arithmetic()) < 0 ||
        PyModule_AddIntConstant(m, "MAX_WORKERS", DHPSF_MAX_WORKERS) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
