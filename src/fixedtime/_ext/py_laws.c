/* Python bindings of the control laws: one evaluation of a law (the
 * controllers' output() and the Python-object loop) and the FTNSM's analysis
 * pieces (sliding variable, implicit step). */
#include "ft_laws.h"
#include "ft_pybuf.h"
#include "ft_pymodule.h"

#define NBUF 13

/* law_eval(code, g, o, h, q, dq, q_d, dq_d, ddq_d, xc, M0, b0, tau, dxc, W) -> ||sigma|| */
static PyObject *py_law_eval(PyObject *self, PyObject *args) {
    int code, n, nx;
    double h, sn = 0.0;
    PyObject *o[NBUF];
    ft_buf b[NBUF];
    const ft_law_family *law;
    ft_law_in in;
    size_t i;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "iOOdOOOOOOOOOOO:law_eval", &code, &o[0], &o[1], &h, &o[2], &o[3], &o[4], &o[5],
                          &o[6], &o[7], &o[8], &o[9], &o[10], &o[11], &o[12]))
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
    if (!ft_buf_get(o[0], "g", 'd', 0, 1, &b[0]) || !ft_buf_get(o[1], "o", 'q', 0, 1, &b[1]))
        goto done;
    if (law->gains_size && b[0].row_len != (Py_ssize_t)law->gains_size(n)) {
        /* name q when the gains row fits another joint count */
        int m;
        for (m = 1; m <= 4096; ++m)
            if (law->gains_size(m) == (long)b[0].row_len) {
                PyErr_Format(PyExc_ValueError, "q has %d entries, but the %s gains row (%zd values) is for %d joints",
                             n, law->name, b[0].row_len, m);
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
        !ft_buf_vector(o[10], "tau", 'd', 1, n, &b[10]) || !ft_buf_vector(o[11], "dxc", 'd', 1, nx > 0 ? nx : 1, &b[11]) ||
        !ft_buf_vector(o[12], "W", 'd', 1, FT_LAW_SCRATCH_ROWS * (Py_ssize_t)n, &b[12]))
        goto done;
    in.n = n;
    in.h = h;
    in.q = (const double *)b[2].data;
    in.dq = (const double *)b[3].data;
    in.q_d = (const double *)b[4].data;
    in.dq_d = (const double *)b[5].data;
    in.ddq_d = (const double *)b[6].data;
    in.xc = (const double *)b[7].data;
    in.M0 = (const double *)b[8].data;
    in.b0 = (const double *)b[9].data;
    sn = law->eval((const double *)b[0].data, (const ft_int *)b[1].data, &in, (double *)b[10].data,
                   (double *)b[11].data, (double *)b[12].data);
done:
    for (i = 0; i < NBUF; ++i) ft_buf_release(&b[i]);
    if (PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(sn);
}

static int ftnsm_rows(PyObject *og, PyObject *oo, PyObject *oW, ft_buf *g, ft_buf *o, ft_buf *W, int *n) {
    memset(g, 0, sizeof *g);
    memset(o, 0, sizeof *o);
    memset(W, 0, sizeof *W);
    if (!ft_buf_get(oW, "W", 'd', 1, 2, W)) return 0;
    *n = (int)(W->row_len);
    if (W->rows != FT_LAW_SCRATCH_ROWS || *n < 1 || !PyBuffer_IsContiguous(&W->view, 'C')) {
        PyErr_SetString(PyExc_ValueError, "W must be a C-contiguous (8, n) float64 array");
        return 0;
    }
    if (!ft_buf_get(og, "g", 'd', 0, 1, g) || !ft_buf_get(oo, "o", 'q', 0, 1, o)) return 0;
    return ft_engine_check_law(FT_LAW_FTNSM, *n, g->row_len, o->row_len) &&
           ft_engine_check_options(FT_LAW_FTNSM, (const ft_int *)o->data, o->row_len, "o");
}

/* ftnsm_surface(g, o, W) -> (chi, chi_dot): sigma and its parts into W rows 2-4 */
static PyObject *py_ftnsm_surface(PyObject *self, PyObject *args) {
    PyObject *og, *oo, *oW, *res = NULL;
    ft_buf g, o, W;
    int n;
    double chi = 0.0, chid = 0.0;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOO:ftnsm_surface", &og, &oo, &oW)) return NULL;
    if (ftnsm_rows(og, oo, oW, &g, &o, &W, &n)) {
        ft_ftnsm_surface(n, (const double *)g.data, (const ft_int *)o.data, (double *)W.data, &chi, &chid);
        res = Py_BuildValue("dd", chi, chid);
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
    double h, nsig, phi, K;
    (void)self;
    if (!PyArg_ParseTuple(args, "OOddddO:ftnsm_implicit_update", &og, &oo, &h, &nsig, &phi, &K, &oW)) return NULL;
    if (ftnsm_rows(og, oo, oW, &g, &o, &W, &n))
        res = PyFloat_FromDouble(ft_ftnsm_implicit_update(n, (const double *)g.data, (const ft_int *)o.data, h, nsig,
                                                          phi, K, (double *)W.data));
    ft_buf_release(&g);
    ft_buf_release(&o);
    ft_buf_release(&W);
    return res;
}

/* law_info(code, n) -> (name, n_state) */
static PyObject *py_law_info(PyObject *self, PyObject *args) {
    int code, n;
    const ft_law_family *law;
    (void)self;
    if (!PyArg_ParseTuple(args, "ii:law_info", &code, &n)) return NULL;
    law = ft_py_law_of(code);
    if (!law || n < 1) {
        PyErr_Format(PyExc_ValueError, "unknown control law %d (or n < 1)", code);
        return NULL;
    }
    return Py_BuildValue("si", law->name, law->n_state(n));
}

PyMethodDef ft_py_law_methods[] = {
    {"law_eval", py_law_eval, METH_VARARGS,
     "law_eval(code, g, o, h, q, dq, q_d, dq_d, ddq_d, xc, M0, b0, tau, dxc, W) -> ||sigma||"},
    {"ftnsm_surface", py_ftnsm_surface, METH_VARARGS, "ftnsm_surface(g, o, W) -> (chi, chi_dot)"},
    {"ftnsm_implicit_update", py_ftnsm_implicit_update, METH_VARARGS,
     "ftnsm_implicit_update(g, o, h, nsig, phi_norm, K, W) -> ||sigma_{k+1}||"},
    {"law_info", py_law_info, METH_VARARGS, "law_info(code, n) -> (name, n_state)"},
    {NULL, NULL, 0, NULL}};
