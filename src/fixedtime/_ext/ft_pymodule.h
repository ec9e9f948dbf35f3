/* What the extension's files share: the method tables module.c collects and the
 * checks that a parameter, gains or option row fits its family. */
#ifndef FIXEDTIME_FT_PYMODULE_H
#define FIXEDTIME_FT_PYMODULE_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "ft_engine.h"

extern PyMethodDef ft_py_run_methods[];
extern PyMethodDef ft_py_plant_methods[];
extern PyMethodDef ft_py_law_methods[];
extern PyMethodDef ft_py_dopri_methods[];
extern PyTypeObject ft_TickType;

/* 1 when a row of `len` values is a parameter row of plant family `code` at n
 * joints, of a true plant (as_model 0) or a controller's model (1); else a
 * ValueError naming `what` */
int ft_engine_check_rows(int code, int as_model, int n, Py_ssize_t len, const char *what);
/* the same for every row of a (rows, len) float64 buffer: the family's own check */
int ft_engine_check_params(int code, int n, const double *p, const char *what);
/* The law family of `code`: a law registered in this process
 * (fixedtime._engine.register_law, codes >= FT_USER_LAW_MIN) or one built into
 * the engine (ft_law_family_of); NULL for an unknown code. Every lookup of a law
 * in the extension goes through it. */
#define FT_USER_LAW_MIN 1000
const ft_law_family *ft_py_law_of(int code);

/* 1 when every code of the option row o is one of its option's values (the law
 * family's option_values); else a ValueError naming `what` */
int ft_engine_check_options(int code, const ft_int *o, Py_ssize_t olen, const char *what);
/* 1 when gains and option rows of these lengths fit law `code` at n joints */
int ft_engine_check_law(int code, int n, Py_ssize_t glen, Py_ssize_t olen);
/* law->prepare of the gains row g and option codes o at n joints into P; 0 with a
 * ValueError naming the law (and `where`, e.g. "CG row 3", when not NULL) otherwise */
int ft_engine_prepare(const ft_law_family *law, int n, const double *g, const ft_int *o, double *P, const char *where);
/* the same into a new buffer of params_size(n) doubles (the caller frees it); NULL with
 * the error set */
double *ft_engine_prepared(const ft_law_family *law, int n, const double *g, const ft_int *o);

#endif /* FIXEDTIME_FT_PYMODULE_H */
