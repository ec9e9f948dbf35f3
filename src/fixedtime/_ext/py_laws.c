/* Python bindings of the control laws: one evaluation of a law (the
 * controllers' output() and the Python-object loop) and the FTNSM's analysis
 * pieces (sliding variable, implicit step). */
#include "ft_laws.h"
#include "ft_pybuf.h"
#include "ft_pymodule.h"

#include <stdlib.h>

#define NBUF 15

/* the joint count (1 .. 4096) whose gains row has `len` values, or 0 */
static int joints_of_row(const ft_law_family *law, Py_ssize_t len) {
    int m;
    for (m = 1; m <= 4096; ++m)
        if (law->gains_size(m) == (long)len) return m;
    return 0;
}

/* law_eval(code, g, o, h, t, q, dq, q_d, dq_d, ddq_d, xc, M0, b0, G0, C0, tau, dxc, W) -> ||sigma||
 * G0 and C0 may be None for a law that does not read them. */
static PyObject *py_law_eval(PyObject *self, PyObject *args) {
    int code, n, nx;
    double h, t, sn = 0.0, *P = NULL;
    PyObject *o[NBUF];
    ft_buf b[NBUF];
    const ft_law_family *law;
    ft_law_in in;
    size_t i;
    long wsize;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "iOOddOOOOOOOOOOOOO:law_eval", &code, &o[0], &o[1], &h, &t, &o[2], &o[3], &o[4],
                          &o[5], &o[6], &o[7], &o[8], &o[9], &o[13], &o[14], &o[10], &o[11], &o[12]))
        return NULL;
    law = ft_py_law_of(code);
    if (!law) {
        PyErr_Format(PyExc_ValueError, "unknown control law %d", code);
        return NULL;
    }
    if (!(h >= 0.0)) {
        PyErr_SetString(PyExc_ValueError, "h (the control period) must be >= 0");
        return NULL;
    }
    /* n from q */
    if (!ft_buf_get(o[2], "q", 'd', 0, 1, &b[2])) return NULL;
    n = (int)b[2].row_len;
    if (n < 1 || n > 4096) {
        PyErr_Format(PyExc_ValueError, "q must have 1 to 4096 entries (one per joint), got %d", n);
        goto done;
    }
    nx = law->n_state(n);
    wsize = law->work_size(n);
    if (!ft_buf_get(o[0], "g", 'd', 0, 1, &b[0]) || !ft_buf_get(o[1], "o", 'q', 0, 1, &b[1]))
        goto done;
    if (law->gains_size && b[0].row_len != (Py_ssize_t)law->gains_size(n)) {
        /* name q when the gains row fits another joint count */
        const int m = joints_of_row(law, b[0].row_len);
        if (m) {
            PyErr_Format(PyExc_ValueError, "q has %d entries, but the %s gains row (%zd values) is for %d joints", n,
                         law->name, b[0].row_len, m);
            goto done;
        }
    }
    if (!ft_engine_check_law(code, n, b[0].row_len, b[1].row_len) ||
        !ft_engine_check_options(code, (const ft_int *)b[1].data, b[1].row_len, "o"))
        goto done;
    if (!ft_buf_vector(o[3], "dq", 'd', 0, n, &b[3]) || !ft_buf_vector(o[4], "q_d", 'd', 0, n, &b[4]) ||
        !ft_buf_vector(o[5], "dq_d", 'd', 0, n, &b[5]) || !ft_buf_vector(o[6], "ddq_d", 'd', 0, n, &b[6]) ||
        !ft_buf_vector(o[7], "xc", 'd', 0, nx > 0 ? nx : 1, &b[7]) ||
        !ft_buf_vector(o[8], "M0", 'd', 0, (Py_ssize_t)n * n, &b[8]) || !ft_buf_vector(o[9], "b0", 'd', 0, n, &b[9]) ||
        !ft_buf_vector(o[10], "tau", 'd', 1, n, &b[10]) || !ft_buf_vector(o[11], "dxc", 'd', 1, nx > 0 ? nx : 1, &b[11]))
        goto done;
    if (!ft_buf_vector(o[12], "W", 'd', 1, wsize > 0 ? wsize : 1, &b[12])) goto done; /* the law's scratch */
    if (o[13] != Py_None && !ft_buf_vector(o[13], "G0", 'd', 0, n, &b[13])) goto done;
    if (o[14] != Py_None && !ft_buf_vector(o[14], "C0", 'd', 0, (Py_ssize_t)n * n, &b[14])) goto done;
    if (((law->needs & FT_NEEDS_G0) && o[13] == Py_None) || ((law->needs & FT_NEEDS_C0) && o[14] == Py_None)) {
        PyErr_Format(PyExc_ValueError, "the %s law reads %s: pass it", law->name,
                     (law->needs & FT_NEEDS_G0) && o[13] == Py_None ? "G0" : "C0");
        goto done;
    }
    if (!(P = ft_engine_prepared(law, n, (const double *)b[0].data, (const ft_int *)b[1].data))) goto done;
    in.n = n;
    in.t = t;
    in.h = h;
    in.q = (const double *)b[2].data;
    in.dq = (const double *)b[3].data;
    in.q_d = (const double *)b[4].data;
    in.dq_d = (const double *)b[5].data;
    in.ddq_d = (const double *)b[6].data;
    in.xc = (const double *)b[7].data;
    in.M0 = (const double *)b[8].data;
    in.b0 = (const double *)b[9].data;
    in.G0 = o[13] != Py_None ? (const double *)b[13].data : NULL;
    in.C0 = o[14] != Py_None ? (const double *)b[14].data : NULL;
    sn = law->eval(P, &in, (double *)b[10].data, (double *)b[11].data, (double *)b[12].data);
done:
    free(P);
    for (i = 0; i < NBUF; ++i) ft_buf_release(&b[i]);
    if (PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(sn);
}

/* law_prepare(code, g, o, P): the law's parameters from the gains row g and the option
 * codes o (the lengths of one joint count n) into P (params_size(n) doubles) */
static PyObject *py_law_prepare(PyObject *self, PyObject *args) {
    int code, n = 0;
    PyObject *og, *oo, *oP;
    ft_buf g, o, P;
    const ft_law_family *law;
    PyObject *res = NULL;
    (void)self;
    memset(&g, 0, sizeof g);
    memset(&o, 0, sizeof o);
    memset(&P, 0, sizeof P);
    if (!PyArg_ParseTuple(args, "iOOO:law_prepare", &code, &og, &oo, &oP)) return NULL;
    if (!(law = ft_py_law_of(code))) {
        PyErr_Format(PyExc_ValueError, "unknown control law %d", code);
        return NULL;
    }
    if (!ft_buf_get(og, "g", 'd', 0, 1, &g) || !ft_buf_get(oo, "o", 'q', 0, 1, &o)) goto done;
    if (!(n = joints_of_row(law, g.row_len))) {
        PyErr_Format(PyExc_ValueError, "g: %zd values fit no joint count of the %s gains row", g.row_len, law->name);
        goto done;
    }
    if (!ft_engine_check_law(code, n, g.row_len, o.row_len) ||
        !ft_engine_check_options(code, (const ft_int *)o.data, o.row_len, "o") ||
        !ft_buf_vector(oP, "P", 'd', 1, (Py_ssize_t)law->params_size(n), &P))
        goto done;
    if (ft_engine_prepare(law, n, (const double *)g.data, (const ft_int *)o.data, (double *)P.data, NULL))
        res = PyLong_FromLong(n);
done:
    ft_buf_release(&g);
    ft_buf_release(&o);
    ft_buf_release(&P);
    return res;
}

/* the FTNSM's parameters from g and o, and its scratch W (FT_FTNSM_WORK_ROWS x n) */
static double *ftnsm_rows(PyObject *og, PyObject *oo, PyObject *oW, ft_buf *g, ft_buf *o, ft_buf *W, int *n) {
    memset(g, 0, sizeof *g);
    memset(o, 0, sizeof *o);
    memset(W, 0, sizeof *W);
    if (!ft_buf_get(oW, "W", 'd', 1, 2, W)) return NULL;
    *n = (int)(W->row_len);
    if (W->rows != FT_FTNSM_WORK_ROWS || *n < 1 || !PyBuffer_IsContiguous(&W->view, 'C')) {
        PyErr_Format(PyExc_ValueError, "W must be a C-contiguous (%d, n) float64 array", FT_FTNSM_WORK_ROWS);
        return NULL;
    }
    if (!ft_buf_get(og, "g", 'd', 0, 1, g) || !ft_buf_get(oo, "o", 'q', 0, 1, o)) return NULL;
    if (!ft_engine_check_law(FT_LAW_FTNSM, *n, g->row_len, o->row_len) ||
        !ft_engine_check_options(FT_LAW_FTNSM, (const ft_int *)o->data, o->row_len, "o"))
        return NULL;
    return ft_engine_prepared(&ft_law_ftnsm, *n, (const double *)g->data, (const ft_int *)o->data);
}

/* ftnsm_surface(g, o, W) -> (chi, chi_dot): sigma and its parts into W rows 2-4 */
static PyObject *py_ftnsm_surface(PyObject *self, PyObject *args) {
    PyObject *og, *oo, *oW, *res = NULL;
    ft_buf g, o, W;
    int n;
    double chi = 0.0, chid = 0.0, *P;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOO:ftnsm_surface", &og, &oo, &oW)) return NULL;
    if ((P = ftnsm_rows(og, oo, oW, &g, &o, &W, &n))) {
        ft_ftnsm_surface(P, (double *)W.data, &chi, &chid);
        res = Py_BuildValue("dd", chi, chid);
        free(P);
    }
    ft_buf_release(&g);
    ft_buf_release(&o);
    ft_buf_release(&W);
    return res;
}

/* ftnsm_implicit_update(g, o, h, nsig, phi_norm, K, W) -> ||sigma_{k+1}|| into W row 6 */
static PyObject *py_ftnsm_implicit_update(PyObject *self, PyObject *args) {
    PyObject *og, *oo, *oW, *res = NULL;
    ft_buf g, o, W;
    int n;
    double h, nsig, phi, K, *P;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOddddO:ftnsm_implicit_update", &og, &oo, &h, &nsig, &phi, &K, &oW)) return NULL;
    if ((P = ftnsm_rows(og, oo, oW, &g, &o, &W, &n))) {
        res = PyFloat_FromDouble(ft_ftnsm_implicit_update(P, h, nsig, phi, K, (double *)W.data));
        free(P);
    }
    ft_buf_release(&g);
    ft_buf_release(&o);
    ft_buf_release(&W);
    return res;
}

/* law_info(code, n) -> (name, n_state, gain_names, needs, params_size, work_size) */
static PyObject *py_law_info(PyObject *self, PyObject *args) {
    int code, n, k = 0;
    const ft_law_family *law;
    PyObject *names, *res;
    (void)self;
    if (!PyArg_ParseTuple(args, "ii:law_info", &code, &n)) return NULL;
    law = ft_py_law_of(code);
    if (!law || n < 1) {
        PyErr_Format(PyExc_ValueError, "unknown control law %d (or n < 1)", code);
        return NULL;
    }
    if (!(names = PyList_New(0))) return NULL;
    for (k = 0; law->gain_names && law->gain_names[k]; ++k) {
        PyObject *s = PyUnicode_FromString(law->gain_names[k]);
        if (!s || PyList_Append(names, s) != 0) {
            Py_XDECREF(s);
            Py_DECREF(names);
            return NULL;
        }
        Py_DECREF(s);
    }
    res = Py_BuildValue("siOill", law->name, law->n_state(n), names, law->needs, law->params_size(n),
                        law->work_size(n));
    Py_DECREF(names);
    return res;
}

PyMethodDef ft_py_law_methods[] = {
    {"law_eval", py_law_eval, METH_VARARGS,
     "law_eval(code, g, o, h, t, q, dq, q_d, dq_d, ddq_d, xc, M0, b0, G0, C0, tau, dxc, W) -> ||sigma||"},
    {"law_prepare", py_law_prepare, METH_VARARGS, "law_prepare(code, g, o, P) -> n: the law's parameters into P"},
    {"ftnsm_surface", py_ftnsm_surface, METH_VARARGS, "ftnsm_surface(g, o, W) -> (chi, chi_dot)"},
    {"ftnsm_implicit_update", py_ftnsm_implicit_update, METH_VARARGS,
     "ftnsm_implicit_update(g, o, h, nsig, phi_norm, K, W) -> ||sigma_{k+1}||"},
    {"law_info", py_law_info, METH_VARARGS,
     "law_info(code, n) -> (name, n_state, gain_names, needs, params_size, work_size)"},
    {NULL, NULL, 0, NULL}};
