/* fixedtime._engine: the CPython extension over the C engine.
 *
 * A thin layer: each py_*.c file defines a method table over one part of the
 * engine (py_run.c the closed loop and the live tick, py_plants.c the plant
 * families' dynamics, py_laws.c the control laws, py_dopri.c the continuous-time
 * integrator); this file collects them into one module. The Python package
 * validates what users pass; the functions here check only what keeps the
 * engine inside its buffers, and release the GIL while it computes. */
#include "ft_pymodule.h"

int ft_engine_check_rows(int code, int as_model, int n, Py_ssize_t len, const char *what) {
    const ft_plant_family *f = ft_plant_family_of(code);
    long want;
    if (!f) {
        PyErr_Format(PyExc_ValueError, "%s: unknown plant family %d", what, code);
        return 0;
    }
    if (!f->param_size) return 1;
    want = f->param_size(n, as_model);
    if (want < 0) {
        PyErr_Format(PyExc_ValueError, "%s: plant family %s has no model with %d joints", what, f->name, n);
        return 0;
    }
    if (len != (Py_ssize_t)want) {
        PyErr_Format(PyExc_ValueError, "%s: a %s parameter row of %d joints has %ld values, got %zd", what,
                     f->name, n, want, len);
        return 0;
    }
    return 1;
}

int ft_engine_check_params(int code, int n, const double *p, const char *what) {
    const ft_plant_family *f = ft_plant_family_of(code);
    if (f && f->check_params && !f->check_params(p, n)) {
        PyErr_Format(PyExc_ValueError, "%s: not a %s parameter row of %d joints", what, f->name, n);
        return 0;
    }
    return 1;
}

int ft_engine_check_law(int code, int n, Py_ssize_t glen, Py_ssize_t olen) {
    const ft_law_family *f = ft_law_family_of(code);
    if (!f) {
        PyErr_Format(PyExc_ValueError, "unknown control law %d", code);
        return 0;
    }
    if (f->gains_size && glen != (Py_ssize_t)f->gains_size(n)) {
        PyErr_Format(PyExc_ValueError, "%s gains: a row of %d joints has %ld values, got %zd", f->name, n,
                     f->gains_size(n), glen);
        return 0;
    }
    if (f->gains_size && olen != (Py_ssize_t)f->n_options) {
        PyErr_Format(PyExc_ValueError, "%s options: %d codes expected, got %zd", f->name, f->n_options, olen);
        return 0;
    }
    return 1;
}

static PyMethodDef no_methods[] = {{NULL, NULL, 0, NULL}};

static struct PyModuleDef engine_module = {
    PyModuleDef_HEAD_INIT, "_engine",
    "The fixedtime C engine: closed loop, live tick, plant dynamics, control laws, integrators.", -1,
    no_methods, NULL, NULL, NULL, NULL};

static int add_methods(PyObject *m, PyMethodDef *table) {
    PyMethodDef *d;
    PyObject *name = PyModule_GetNameObject(m);
    if (!name) return 0;
    for (d = table; d->ml_name; ++d) {
        PyObject *f = PyCFunction_NewEx(d, NULL, name);
        if (!f || PyModule_AddObject(m, d->ml_name, f) != 0) {
            Py_XDECREF(f);
            Py_DECREF(name);
            return 0;
        }
    }
    Py_DECREF(name);
    return 1;
}

PyMODINIT_FUNC PyInit__engine(void) {
    PyObject *m = PyModule_Create(&engine_module);
    if (!m) return NULL;
    if (!add_methods(m, ft_py_run_methods) || !add_methods(m, ft_py_plant_methods) ||
        !add_methods(m, ft_py_law_methods) || !add_methods(m, ft_py_dopri_methods))
        goto fail;
    if (PyType_Ready(&ft_TickType) < 0) goto fail;
    Py_INCREF(&ft_TickType);
    if (PyModule_AddObject(m, "Tick", (PyObject *)&ft_TickType) != 0) {
        Py_DECREF(&ft_TickType);
        goto fail;
    }
#if defined(__VERSION__)
    if (PyModule_AddStringConstant(m, "COMPILER", __VERSION__)) goto fail;
#endif
    if (PyModule_AddIntConstant(m, "STATUS_OK", 0) || PyModule_AddIntConstant(m, "STATUS_DIVERGED", 1) ||
        PyModule_AddIntConstant(m, "STATUS_NONFINITE", 2))
        goto fail;
    return m;
fail:
    Py_DECREF(m);
    return NULL;
}
