/* Python bindings of the plant families' dynamics, for the plant classes
 * (mass_matrix, bias, coriolis_matrix, forward_dynamics) and the benchmark.
 * The caller passes every array, outputs and scratch included (sized with the
 * *_work_size functions); n is taken from the parameter row and checked against
 * every array. */
#include "ft_nlink.h"
#include "ft_pybuf.h"
#include "ft_pymodule.h"
#include "ft_tree.h"
#include "ft_twolink.h"

#define RELEASE_ALL(arr)                                                    \
    do {                                                                    \
        size_t i_;                                                          \
        for (i_ = 0; i_ < sizeof(arr) / sizeof((arr)[0]); ++i_) ft_buf_release(&(arr)[i_]); \
    } while (0)

/* the tree row p with its n, checked (a view the caller releases) */
static int tree_row(PyObject *o, ft_buf *p, int *n) {
    double v;
    if (!ft_buf_get(o, "p", 'd', 0, 1, p)) return 0;
    v = p->row_len > 0 ? ((const double *)p->data)[0] : 0.0;
    if (!(v >= 1.0 && v <= 4096.0 && v == (double)(int)v) ||
        p->row_len != (Py_ssize_t)ft_tree_param_size((int)v)) {
        PyErr_Format(PyExc_ValueError, "p: not a tree parameter row (size %zd)", p->row_len);
        ft_buf_release(p);
        return 0;
    }
    *n = (int)v;
    return 1;
}

static PyObject *py_tree_mass(PyObject *self, PyObject *args) {
    PyObject *op, *oq, *oM, *ow;
    ft_buf b[4];
    int n;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "OOOO:tree_mass", &op, &oq, &oM, &ow)) return NULL;
    if (!tree_row(op, &b[0], &n)) return NULL;
    if (ft_buf_vector(oq, "q", 'd', 0, n, &b[1]) && ft_buf_vector(oM, "M", 'd', 1, (Py_ssize_t)n * n, &b[2]) &&
        ft_buf_vector(ow, "ws", 'd', 1, (Py_ssize_t)ft_tree_work_size(n), &b[3]))
        ft_tree_mass((const double *)b[0].data, (const double *)b[1].data, (double *)b[2].data, (double *)b[3].data);
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyObject *py_tree_bias(PyObject *self, PyObject *args) {
    PyObject *op, *oq, *odq, *ob, *ow;
    ft_buf b[5];
    int n;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "OOOOO:tree_bias", &op, &oq, &odq, &ob, &ow)) return NULL;
    if (!tree_row(op, &b[0], &n)) return NULL;
    if (ft_buf_vector(oq, "q", 'd', 0, n, &b[1]) && ft_buf_vector(odq, "dq", 'd', 0, n, &b[2]) &&
        ft_buf_vector(ob, "b", 'd', 1, n, &b[3]) &&
        ft_buf_vector(ow, "ws", 'd', 1, (Py_ssize_t)ft_tree_work_size(n), &b[4]))
        ft_tree_bias((const double *)b[0].data, (const double *)b[1].data, (const double *)b[2].data,
                     (double *)b[3].data, (double *)b[4].data);
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyObject *py_tree_forward(PyObject *self, PyObject *args) {
    PyObject *op, *oq, *odq, *otau, *oout, *oM, *ob, *oL, *ow;
    ft_buf b[9];
    int n, ok = 0;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "OOOOOOOOO:tree_forward", &op, &oq, &odq, &otau, &oout, &oM, &ob, &oL, &ow))
        return NULL;
    if (!tree_row(op, &b[0], &n)) return NULL;
    if (ft_buf_vector(oq, "q", 'd', 0, n, &b[1]) && ft_buf_vector(odq, "dq", 'd', 0, n, &b[2]) &&
        ft_buf_vector(otau, "tau", 'd', 0, n, &b[3]) && ft_buf_vector(oout, "out", 'd', 1, n, &b[4]) &&
        ft_buf_vector(oM, "M", 'd', 1, (Py_ssize_t)n * n, &b[5]) && ft_buf_vector(ob, "b", 'd', 1, n, &b[6]) &&
        ft_buf_vector(oL, "L", 'd', 1, (Py_ssize_t)n * n, &b[7]) &&
        ft_buf_vector(ow, "ws", 'd', 1, (Py_ssize_t)ft_tree_work_size(n), &b[8]))
        ok = ft_tree_forward((const double *)b[0].data, (const double *)b[1].data, (const double *)b[2].data,
                             (const double *)b[3].data, (double *)b[4].data, (double *)b[5].data,
                             (double *)b[6].data, (double *)b[7].data, (double *)b[8].data);
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    return PyBool_FromLong(ok);
}

static PyObject *py_tree_forward_many(PyObject *self, PyObject *args) {
    PyObject *op, *oQ, *oDQ, *oTAU, *oout, *oM, *ob, *oL, *ow;
    ft_buf b[9];
    int n;
    double s = 0.0;
    Py_ssize_t rows = 0;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "OOOOOOOOO:tree_forward_many", &op, &oQ, &oDQ, &oTAU, &oout, &oM, &ob, &oL, &ow))
        return NULL;
    if (!tree_row(op, &b[0], &n)) return NULL;
    {
        ft_buf shape;
        if (!ft_buf_get(oQ, "Q", 'd', 0, 2, &shape)) {
            ft_buf_release(&b[0]);
            return NULL;
        }
        rows = shape.rows;
        ft_buf_release(&shape);
    }
    if (ft_buf_vector(oQ, "Q", 'd', 0, rows * n, &b[1]) && ft_buf_vector(oDQ, "DQ", 'd', 0, rows * n, &b[2]) &&
        ft_buf_vector(oTAU, "TAU", 'd', 0, rows * n, &b[3]) && ft_buf_vector(oout, "out", 'd', 1, n, &b[4]) &&
        ft_buf_vector(oM, "M", 'd', 1, (Py_ssize_t)n * n, &b[5]) && ft_buf_vector(ob, "b", 'd', 1, n, &b[6]) &&
        ft_buf_vector(oL, "L", 'd', 1, (Py_ssize_t)n * n, &b[7]) &&
        ft_buf_vector(ow, "ws", 'd', 1, (Py_ssize_t)ft_tree_work_size(n), &b[8])) {
        Py_BEGIN_ALLOW_THREADS
        s = ft_tree_forward_many((const double *)b[0].data, rows, (const double *)b[1].data,
                                 (const double *)b[2].data, (const double *)b[3].data, (double *)b[4].data,
                                 (double *)b[5].data, (double *)b[6].data, (double *)b[7].data, (double *)b[8].data);
        Py_END_ALLOW_THREADS
    }
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    return PyFloat_FromDouble(s);
}

static PyObject *py_tree_coriolis(PyObject *self, PyObject *args) {
    PyObject *op, *oq, *odq, *oC, *ow;
    ft_buf b[5];
    int n;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "OOOOO:tree_coriolis", &op, &oq, &odq, &oC, &ow)) return NULL;
    if (!tree_row(op, &b[0], &n)) return NULL;
    if (ft_buf_vector(oq, "q", 'd', 0, n, &b[1]) && ft_buf_vector(odq, "dq", 'd', 0, n, &b[2]) &&
        ft_buf_vector(oC, "C", 'd', 1, (Py_ssize_t)n * n, &b[3]) &&
        ft_buf_vector(ow, "scratch", 'd', 1, (Py_ssize_t)ft_tree_coriolis_work_size(n), &b[4]))
        ft_tree_coriolis((const double *)b[0].data, (const double *)b[1].data, (const double *)b[2].data,
                         (double *)b[3].data, (double *)b[4].data);
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

static PyObject *py_size(PyObject *args, const char *fmt, size_t (*f)(int)) {
    int n;
    if (!PyArg_ParseTuple(args, fmt, &n)) return NULL;
    if (n < 1 || n > 4096) {
        PyErr_Format(PyExc_ValueError, "n must be in [1, 4096], got %d", n);
        return NULL;
    }
    return PyLong_FromSize_t(f(n));
}
static PyObject *py_tree_work_size(PyObject *s, PyObject *a) { (void)s; return py_size(a, "i:tree_work_size", ft_tree_work_size); }
static PyObject *py_tree_param_size(PyObject *s, PyObject *a) { (void)s; return py_size(a, "i:tree_param_size", ft_tree_param_size); }
static PyObject *py_tree_coriolis_work_size(PyObject *s, PyObject *a) {
    (void)s;
    return py_size(a, "i:tree_coriolis_work_size", ft_tree_coriolis_work_size);
}

/* mcg(code, p, q, dq, M, C, G): M(q), C(q, dq), G(q) of a two-link (code 0) or
 * n-link (code 1) arm */
static PyObject *py_mcg(PyObject *self, PyObject *args) {
    int code, n;
    PyObject *op, *oq, *odq, *oM, *oC, *oG;
    ft_buf b[7];
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "iOOOOOO:mcg", &code, &op, &oq, &odq, &oM, &oC, &oG)) return NULL;
    if (code != FT_PLANT_TWOLINK && code != FT_PLANT_NLINK) {
        PyErr_Format(PyExc_ValueError, "mcg: plant family %d has no M, C, G form (0 two-link, 1 n-link)", code);
        return NULL;
    }
    if (!ft_buf_get(op, "p", 'd', 0, 1, &b[0])) return NULL;
    if (code == FT_PLANT_TWOLINK) {
        n = 2;
    } else {
        double v = b[0].row_len > 0 ? ((const double *)b[0].data)[0] : 0.0;
        n = (v >= 1.0 && v <= 4096.0 && v == (double)(int)v) ? (int)v : 0;
    }
    if (n < 1 || !ft_engine_check_rows(code, 0, n, b[0].row_len, "p") || !ft_engine_check_params(code, n, (const double *)b[0].data, "p")) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "p: not an n-link parameter row");
        ft_buf_release(&b[0]);
        return NULL;
    }
    if (ft_buf_vector(oq, "q", 'd', 0, n, &b[1]) && ft_buf_vector(odq, "dq", 'd', 0, n, &b[2]) &&
        ft_buf_vector(oM, "M", 'd', 1, (Py_ssize_t)n * n, &b[3]) &&
        ft_buf_vector(oC, "C", 'd', 1, (Py_ssize_t)n * n, &b[4]) && ft_buf_vector(oG, "G", 'd', 1, n, &b[5])) {
        const double *p = (const double *)b[0].data, *q = (const double *)b[1].data, *dq = (const double *)b[2].data;
        if (code == FT_PLANT_TWOLINK)
            ft_twolink_mcg_row(p, q, dq, (double *)b[3].data, (double *)b[4].data, (double *)b[5].data);
        else
            ft_nlink_mcg(p, q, dq, (double *)b[3].data, (double *)b[4].data, (double *)b[5].data);
    }
    RELEASE_ALL(b);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

/* the family of `code` with n and the row p checked (as_model: a model row) */
static const ft_plant_family *family_row(int code, int as_model, PyObject *op, ft_buf *p, int n) {
    const ft_plant_family *f = ft_plant_family_of(code);
    if (!f) {
        PyErr_Format(PyExc_ValueError, "unknown plant family %d", code);
        return NULL;
    }
    if (n < 1 || n > 4096) {
        PyErr_Format(PyExc_ValueError, "q must have 1 to 4096 entries (one per joint), got %d", n);
        return NULL;
    }
    if (f->param_size && f->param_size(n, as_model) < 0) {
        PyErr_Format(PyExc_ValueError, "q has %d entries, but plant family %s has no model with %d joints", n,
                     f->name, n);
        return NULL;
    }
    if (!ft_buf_get(op, "p", 'd', 0, 1, p)) return NULL;
    if (!ft_engine_check_rows(code, as_model, n, p->row_len, "p") ||
        !ft_engine_check_params(code, n, (const double *)p->data, "p")) {
        ft_buf_release(p);
        return NULL;
    }
    return f;
}

/* plant_work_size(code, n): doubles of scratch of the family's accel and bias */
static PyObject *py_plant_work_size(PyObject *self, PyObject *args) {
    int code, n;
    const ft_plant_family *f;
    (void)self;
    if (!PyArg_ParseTuple(args, "ii:plant_work_size", &code, &n)) return NULL;
    f = ft_plant_family_of(code);
    if (!f || n < 1 || n > 4096) {
        PyErr_Format(PyExc_ValueError, "unknown plant family %d (or n %d outside [1, 4096])", code, n);
        return NULL;
    }
    return PyLong_FromSize_t(f->work_size ? f->work_size(n) : 0);
}

/* plant_accel(code, p, q, dq, tau, d, acc, ws) -> ok: the family's true-plant acceleration */
static PyObject *py_plant_accel(PyObject *self, PyObject *args) {
    int code, n, ok = 0;
    PyObject *op, *o[6];
    ft_buf p, b[6];
    const ft_plant_family *f;
    size_t i;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "iOOOOOOO:plant_accel", &code, &op, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5]))
        return NULL;
    {
        ft_buf q;
        if (!ft_buf_get(o[0], "q", 'd', 0, 1, &q)) return NULL;
        n = (int)q.row_len;
        ft_buf_release(&q);
    }
    if (!(f = family_row(code, 0, op, &p, n))) return NULL;
    if (ft_buf_vector(o[0], "q", 'd', 0, n, &b[0]) && ft_buf_vector(o[1], "dq", 'd', 0, n, &b[1]) &&
        ft_buf_vector(o[2], "tau", 'd', 0, n, &b[2]) && ft_buf_vector(o[3], "d", 'd', 0, n, &b[3]) &&
        ft_buf_vector(o[4], "acc", 'd', 1, n, &b[4]) &&
        ft_buf_vector(o[5], "ws", 'd', 1, (Py_ssize_t)(f->work_size ? f->work_size(n) : 0), &b[5]))
        ok = f->accel((const double *)p.data, n, (const double *)b[0].data, (const double *)b[1].data,
                      (const double *)b[2].data, (const double *)b[3].data, (double *)b[4].data, (double *)b[5].data);
    ft_buf_release(&p);
    for (i = 0; i < 6; ++i) ft_buf_release(&b[i]);
    if (PyErr_Occurred()) return NULL;
    return PyBool_FromLong(ok);
}

/* model_bias(code, p, q, dq, M0, b0, ws): the family's nominal-model M0 and b0 */
static PyObject *py_model_bias(PyObject *self, PyObject *args) {
    int code, n;
    PyObject *op, *o[5];
    ft_buf p, b[5];
    const ft_plant_family *f;
    size_t i;
    (void)self;
    memset(b, 0, sizeof b);
    if (!PyArg_ParseTuple(args, "iOOOOOO:model_bias", &code, &op, &o[0], &o[1], &o[2], &o[3], &o[4])) return NULL;
    {
        ft_buf q;
        if (!ft_buf_get(o[0], "q", 'd', 0, 1, &q)) return NULL;
        n = (int)q.row_len;
        ft_buf_release(&q);
    }
    if (!(f = family_row(code, 1, op, &p, n))) return NULL;
    if (ft_buf_vector(o[0], "q", 'd', 0, n, &b[0]) && ft_buf_vector(o[1], "dq", 'd', 0, n, &b[1]) &&
        ft_buf_vector(o[2], "M0", 'd', 1, (Py_ssize_t)n * n, &b[2]) && ft_buf_vector(o[3], "b0", 'd', 1, n, &b[3]) &&
        ft_buf_vector(o[4], "ws", 'd', 1, (Py_ssize_t)(f->work_size ? f->work_size(n) : 0), &b[4]))
        f->bias((const double *)p.data, n, (const double *)b[0].data, (const double *)b[1].data, (double *)b[2].data,
                (double *)b[3].data, (double *)b[4].data);
    ft_buf_release(&p);
    for (i = 0; i < 5; ++i) ft_buf_release(&b[i]);
    if (PyErr_Occurred()) return NULL;
    Py_RETURN_NONE;
}

/* gaussian(seed, k, j, stream) -> the engine's noise draw (tests, the Python loop) */
static PyObject *py_gaussian(PyObject *self, PyObject *args) {
    long long seed, k, j, s;
    (void)self;
    if (!PyArg_ParseTuple(args, "LLLL:gaussian", &seed, &k, &j, &s)) return NULL;
    return PyFloat_FromDouble(ft_gaussian(seed, k, j, s));
}

PyMethodDef ft_py_plant_methods[] = {
    {"tree_mass", py_tree_mass, METH_VARARGS, "tree_mass(p, q, M, ws): M(q) of a tree into M"},
    {"tree_bias", py_tree_bias, METH_VARARGS, "tree_bias(p, q, dq, b, ws): C dq + G into b"},
    {"tree_forward", py_tree_forward, METH_VARARGS, "tree_forward(p, q, dq, tau, out, M, b, L, ws) -> ok"},
    {"tree_forward_many", py_tree_forward_many, METH_VARARGS,
     "tree_forward_many(p, Q, DQ, TAU, out, M, b, L, ws) -> sum of the first joint's accelerations"},
    {"tree_coriolis", py_tree_coriolis, METH_VARARGS, "tree_coriolis(p, q, dq, C, scratch): C(q, dq) into C"},
    {"tree_work_size", py_tree_work_size, METH_VARARGS, "doubles of scratch of the tree functions"},
    {"tree_param_size", py_tree_param_size, METH_VARARGS, "values of a tree parameter row"},
    {"tree_coriolis_work_size", py_tree_coriolis_work_size, METH_VARARGS, "doubles of scratch of tree_coriolis"},
    {"mcg", py_mcg, METH_VARARGS, "mcg(code, p, q, dq, M, C, G): two-link or n-link M, C, G"},
    {"plant_work_size", py_plant_work_size, METH_VARARGS, "plant_work_size(code, n)"},
    {"plant_accel", py_plant_accel, METH_VARARGS, "plant_accel(code, p, q, dq, tau, d, acc, ws) -> ok"},
    {"model_bias", py_model_bias, METH_VARARGS, "model_bias(code, p, q, dq, M0, b0, ws)"},
    {"gaussian", py_gaussian, METH_VARARGS, "gaussian(seed, k, j, stream): the noise generator's draw"},
    {NULL, NULL, 0, NULL}};
