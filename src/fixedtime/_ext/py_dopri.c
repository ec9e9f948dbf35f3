/* Python bindings of the continuous-time integrator (ft_dopri.c). */
#include "ft_pymodule.h"

PyMethodDef ft_py_dopri_methods[] = {{NULL, NULL, 0, NULL}};
