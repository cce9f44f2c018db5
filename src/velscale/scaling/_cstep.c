/*
 * velscale.scaling._cstep: the call path of VelocityScaler.step for the built-in laws on 4 axes.
 *
 * One METH_FASTCALL function checks the sample's types, allocates the output vector, calls the
 * compiled step through its address (the Numba @cfunc `velscale.scaling._ckernel.step_kernel`,
 * which runs `velscale.scaling._entries.scaler_fast`: the law's maths is not here) and builds the
 * ScalingStep record. Anything it does not take (another type, layout or length, a kernel error)
 * it hands back to the Python/Numba path untouched, which gives the same result or raises the
 * same error. Optional at build time: without it the block uses the Numba path (same bits).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdint.h>

#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>

/* must match velscale.scaling._entries (WS_*) and velscale.scaling._ckernel (SC_*) */
#define WS_AXES 2
#define WS_STATE 3
#define WS_ROWS 4
#define WS_HEADER 5
#define SC_SV 0
#define SC_SA 1
#define SC_AMP 2
#define SC_RATE 3
#define SC_DT 4
#define SC_DONE 5
#define SC_SIZE 6
#define BAD_LENGTH 15
#define MAX_AXES 64
#define ABI 1
#define RECORD_FIELDS 9 /* the fields of ScalingStep, in the order step fills them */

typedef int64_t (*step_kernel_t)(double *ws, double *c, double t, double *out, double *scalars);

static step_kernel_t kernel = NULL;
static PyTypeObject *record = NULL; /* ScalingStep: a tuple subclass of 9 fields */

static PyObject *
cstep_bind(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 2) {
        PyErr_SetString(PyExc_TypeError, "bind(address, record) takes 2 arguments");
        return NULL;
    }
    void *address = PyLong_AsVoidPtr(args[0]);
    if (address == NULL) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "bind: address must not be 0");
        return NULL;
    }
    PyObject *rec = args[1];
    if (!PyType_Check(rec) || !PyType_IsSubtype((PyTypeObject *)rec, &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "bind: record must be a tuple subclass (ScalingStep)");
        return NULL;
    }
    PyObject *fields = PyObject_GetAttrString(rec, "_fields");
    Py_ssize_t count = fields == NULL ? -1 : PyObject_Length(fields);
    Py_XDECREF(fields);
    if (count != RECORD_FIELDS) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError,
                     "bind: record must be ScalingStep with %d fields (nu_s, s_v, s_a, amp_mask, "
                     "rate_mask, dt, held, faults, timed_out), got %zd",
                     RECORD_FIELDS, count);
        return NULL;
    }
    Py_INCREF(rec);
    Py_XSETREF(record, (PyTypeObject *)rec);
    kernel = (step_kernel_t)address;
    Py_RETURN_NONE;
}

/* a 1-d, aligned, native-endian, C-contiguous float64 ndarray (not a subclass) */
static int
plain_vector(PyObject *o)
{
    if (!PyArray_CheckExact(o))
        return 0;
    PyArrayObject *a = (PyArrayObject *)o;
    return PyArray_NDIM(a) == 1 && PyArray_TYPE(a) == NPY_DOUBLE && PyArray_ISCARRAY_RO(a) &&
           PyArray_ISNOTSWAPPED(a);
}

static PyObject *
cstep_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (nargs != 4) {
        PyErr_SetString(PyExc_TypeError, "step(ws, c, t, faults) takes 4 arguments");
        return NULL;
    }
    if (kernel == NULL) {
        PyErr_SetString(PyExc_RuntimeError, "step: bind(address, record) was not called");
        return NULL;
    }
    PyObject *ows = args[0], *oc = args[1], *ot = args[2], *faults = args[3];
    if (!plain_vector(ows) || !PyArray_ISWRITEABLE((PyArrayObject *)ows) ||
        PyArray_DIM((PyArrayObject *)ows, 0) < WS_HEADER) {
        PyErr_SetString(PyExc_TypeError, "step: ws must be a block's workspace");
        return NULL;
    }
    /* not ours: the caller's Numba path reads it (and raises what it raises) */
    if (!PyFloat_Check(ot) || !plain_vector(oc))
        Py_RETURN_NONE;
    double *ws = (double *)PyArray_DATA((PyArrayObject *)ows);
    npy_intp n = PyArray_DIM((PyArrayObject *)oc, 0);
    if ((double)n != ws[WS_AXES] || n > MAX_AXES)
        Py_RETURN_NONE; /* e.g. a 6-vector: BAD_LENGTH on the Numba path, then its general path */
    if (PyArray_DIM((PyArrayObject *)ows, 0) !=
        WS_HEADER + (npy_intp)ws[WS_STATE] + (npy_intp)ws[WS_ROWS] * n) {
        PyErr_SetString(PyExc_TypeError, "step: ws does not match its header");
        return NULL;
    }
    double t = PyFloat_AS_DOUBLE(ot);
    PyObject *out = PyArray_SimpleNew(1, &n, NPY_DOUBLE);
    if (out == NULL)
        return NULL;
    double sc[SC_SIZE];
    sc[SC_DONE] = 0.0;
    int64_t st = kernel(ws, (double *)PyArray_DATA((PyArrayObject *)oc), t,
                        (double *)PyArray_DATA((PyArrayObject *)out), sc);
    if (sc[SC_DONE] != 1.0 || st == BAD_LENGTH) { /* an error inside the kernel: state untouched */
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    if (st != 0) /* an invalid sample: (status, out, dt) for the caller's message or hold */
        return Py_BuildValue("(LNd)", (long long)st, out, sc[SC_DT]);
    PyObject *rec = record->tp_alloc(record, RECORD_FIELDS);
    PyObject *s_v = PyFloat_FromDouble(sc[SC_SV]);
    PyObject *s_a = PyFloat_FromDouble(sc[SC_SA]);
    PyObject *amp = PyLong_FromLongLong((long long)sc[SC_AMP]);
    PyObject *rate = PyLong_FromLongLong((long long)sc[SC_RATE]);
    PyObject *dt = PyFloat_FromDouble(sc[SC_DT]);
    if (rec == NULL || s_v == NULL || s_a == NULL || amp == NULL || rate == NULL || dt == NULL) {
        Py_XDECREF(rec);
        Py_XDECREF(s_v);
        Py_XDECREF(s_a);
        Py_XDECREF(amp);
        Py_XDECREF(rate);
        Py_XDECREF(dt);
        Py_DECREF(out);
        return NULL;
    }
    PyTuple_SET_ITEM(rec, 0, out);
    PyTuple_SET_ITEM(rec, 1, s_v);
    PyTuple_SET_ITEM(rec, 2, s_a);
    PyTuple_SET_ITEM(rec, 3, amp);
    PyTuple_SET_ITEM(rec, 4, rate);
    PyTuple_SET_ITEM(rec, 5, dt);
    Py_INCREF(Py_False);
    PyTuple_SET_ITEM(rec, 6, Py_False); /* held */
    Py_INCREF(faults);
    PyTuple_SET_ITEM(rec, 7, faults);
    Py_INCREF(Py_False);
    PyTuple_SET_ITEM(rec, 8, Py_False); /* timed_out */
    return rec;
}

static PyMethodDef cstep_methods[] = {
    {"bind", (PyCFunction)(void (*)(void))cstep_bind, METH_FASTCALL,
     "bind(address, record): the step kernel's address and the record type, once."},
    {"step", (PyCFunction)(void (*)(void))cstep_step, METH_FASTCALL,
     "step(ws, c, t, faults): a ScalingStep, (status, out, dt) for an invalid sample, or None "
     "for input this path does not take (nothing was changed)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef cstep_module = {
    PyModuleDef_HEAD_INIT, "velscale.scaling._cstep",
    "The C call path of VelocityScaler.step (see velscale.scaling.scaler).", -1, cstep_methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__cstep(void)
{
    import_array();
    PyObject *m = PyModule_Create(&cstep_module);
    if (m == NULL)
        return NULL;
    if (PyModule_AddIntConstant(m, "ABI", ABI) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
