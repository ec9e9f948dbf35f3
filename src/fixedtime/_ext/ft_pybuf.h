/* Buffers of the Python objects the extension receives (NumPy arrays or anything
 * with the buffer protocol), checked once per call: element type, shape and the
 * layout the engine needs. Every failure sets a Python exception naming the
 * argument and returns 0. The helpers are static inline: a file that includes
 * this header and uses only some of them compiles without unused-function
 * warnings. */
#ifndef FIXEDTIME_FT_PYBUF_H
#define FIXEDTIME_FT_PYBUF_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <string.h>

#include "ft_engine.h"

typedef struct {
    Py_buffer view;
    int held;
    char *data;
    Py_ssize_t row_stride; /* bytes between rows of a (rows, ...) array; 0 for a broadcast row */
    Py_ssize_t rows;       /* extent of the first dimension (1 for a 1-D array) */
    Py_ssize_t row_len;    /* elements per row (product of the other dimensions) */
} ft_buf;

static inline void ft_buf_release(ft_buf *b) {
    if (b->held) {
        PyBuffer_Release(&b->view);
        b->held = 0;
    }
}

static inline int ft_format_ok(const char *fmt, char kind) {
    if (fmt == NULL) return kind == 'B';
    if (fmt[0] == '<' || fmt[0] == '=' || fmt[0] == '@') ++fmt;
    if (kind == 'd') return strcmp(fmt, "d") == 0;
    /* 64-bit signed integers: 'q', or 'l' where long is 64 bits */
    if (kind == 'q') return strcmp(fmt, "q") == 0 || (sizeof(long) == 8 && strcmp(fmt, "l") == 0);
    return 0;
}

/* Get `obj` as float64 ('d') or int64 ('q') elements. `ndim` is the number of
 * dimensions required (1, 2 or 3; 0: any). Rows (the first dimension) may have
 * any stride, 0 included (a broadcast row); within a row the elements must be
 * C-contiguous. */
static inline int ft_buf_get(PyObject *obj, const char *name, char kind, int writable, int ndim, ft_buf *b) {
    int flags = PyBUF_STRIDES | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    Py_ssize_t item = 8, expect, i;
    memset(b, 0, sizeof(*b));
    if (PyObject_GetBuffer(obj, &b->view, flags) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s must be a%s %s array, got %.80s", name, writable ? " writable" : "",
                     kind == 'd' ? "float64" : "int64", Py_TYPE(obj)->tp_name);
        return 0;
    }
    b->held = 1;
    if (b->view.itemsize != item || !ft_format_ok(b->view.format, kind)) {
        PyErr_Format(PyExc_TypeError, "%s must be a %s array, got format '%s'", name,
                     kind == 'd' ? "float64" : "int64", b->view.format ? b->view.format : "B");
        ft_buf_release(b);
        return 0;
    }
    if (ndim && b->view.ndim != ndim) {
        PyErr_Format(PyExc_ValueError, "%s must have %d dimension(s), got %d", name, ndim, b->view.ndim);
        ft_buf_release(b);
        return 0;
    }
    b->data = (char *)b->view.buf;
    if (b->view.ndim == 0) {
        b->rows = 1;
        b->row_len = 1;
        b->row_stride = 0;
        return 1;
    }
    b->rows = b->view.ndim >= 2 ? b->view.shape[0] : 1;
    b->row_stride = b->view.ndim >= 2 ? b->view.strides[0] : 0;
    b->row_len = 1;
    for (i = b->view.ndim >= 2 ? 1 : 0; i < b->view.ndim; ++i) b->row_len *= b->view.shape[i];
    /* contiguity within a row */
    expect = item;
    for (i = b->view.ndim - 1; i >= (b->view.ndim >= 2 ? 1 : 0); --i) {
        if (b->view.shape[i] > 1 && b->view.strides[i] != expect) {
            PyErr_Format(PyExc_ValueError, "%s must be C-contiguous within each row", name);
            ft_buf_release(b);
            return 0;
        }
        expect *= b->view.shape[i];
    }
    if (writable && b->rows > 1 && b->row_stride == 0) {
        PyErr_Format(PyExc_ValueError, "%s: an output cannot be a broadcast array", name);
        ft_buf_release(b);
        return 0;
    }
    return 1;
}

/* Require at least `rows` rows (or a single row, broadcast) of exactly `len` elements. */
static inline int ft_buf_rows(ft_buf *b, const char *name, Py_ssize_t rows, Py_ssize_t len) {
    if (b->row_len != len) {
        PyErr_Format(PyExc_ValueError, "%s: rows of %zd elements expected, got %zd", name, len, b->row_len);
        return 0;
    }
    if (b->view.ndim >= 2 && b->rows != rows && b->rows != 1) {
        PyErr_Format(PyExc_ValueError, "%s: %zd rows expected, got %zd", name, rows, b->rows);
        return 0;
    }
    if (b->view.ndim >= 2 && b->rows == 1) b->row_stride = 0;
    return 1;
}

static inline double *ft_row_d(const ft_buf *b, Py_ssize_t r) { return (double *)(b->data + r * b->row_stride); }
static inline ft_int *ft_row_q(const ft_buf *b, Py_ssize_t r) { return (ft_int *)(b->data + r * b->row_stride); }

/* the whole buffer as one contiguous vector of exactly `len` elements */
static inline int ft_buf_vector(PyObject *obj, const char *name, char kind, int writable, Py_ssize_t len, ft_buf *b) {
    if (!ft_buf_get(obj, name, kind, writable, 0, b)) return 0;
    if (b->view.len / 8 != len || !PyBuffer_IsContiguous(&b->view, 'C')) {
        PyErr_Format(PyExc_ValueError, "%s must be a contiguous array of %zd elements, got %zd", name, len,
                     b->view.len / 8);
        ft_buf_release(b);
        return 0;
    }
    return 1;
}

#endif /* FIXEDTIME_FT_PYBUF_H */
