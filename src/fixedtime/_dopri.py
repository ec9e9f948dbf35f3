"""The continuous-time integrator of the C engine (``src/fixedtime/c/ft_dopri.c``):
an error-controlled Dormand-Prince 5(4) pair with PI step control, dense output
and the location of where a monitored quantity crosses a level.

The scheme (Hairer, Norsett & Wanner, "Solving Ordinary Differential Equations
I", Sec. II.4 and IV.2): seven stages, first same as last; the local error from
the embedded 4th-order solution in the mixed norm
||err_i / (atol + rtol max(|x_i|, |x_new_i|))||_rms; safety factor 0.9, the new
step between 0.2x and 10x the old one, no growth right after a rejected step,
PI stabilisation beta = 0.04; the 4th-order continuous extension to locate a
crossing inside a step. One tableau and one solver serve the package: the
continuous-time certificate (:mod:`fixedtime.studies.certify.continuous`) and
the reduced sliding dynamics of :mod:`fixedtime.bounds`.

Status codes (the first event stops a run): ``ADAPT_OK`` reached t1;
``ADAPT_MIN_STEP`` a step at the minimum step size failed the error test (the
integrator cannot resolve the solution: undecided, not a pass);
``ADAPT_MAX_STEPS`` the budget of step attempts was used up; ``ADAPT_NONFINITE``
a state or derivative is not finite (or a mass matrix is not positive definite);
``ADAPT_BOUND`` one of the first ``nb`` state components left [-bound, bound].

Systems and their arrays (p float64, ip int64, w float64 scratch whose w[0] is
the right-hand side's report slot; ``peak`` is its maximum over accepted
points). Their layouts are documented in ``ft_dopri.h``:

``SYS_FIXED_TIME``  x' = -(sig^(1-m)(x) + sig^(1+m)(x)), p = [m]; monitor |x|.
``SYS_OSCILLATOR``  x' = v, v' = -w^2 x, p = [w]; monitor |x|.
``SYS_CLOSED_LOOP`` the paper's closed loop, x = (q, dq, xc): the true plant with
                    the controller evaluated continuously, reference (27) and
                    disturbance (26) in closed form; monitor ||q - q_ref(t)||
                    (2-norm, or max norm with ip[8] = 1); report max_i |tau_i|.
``SYS_REDUCED``     the reduced sliding dynamics of Theorem 1 in
                    P_i = |z1_i|^(1 - r) (see :mod:`fixedtime.bounds`).
"""

from __future__ import annotations

import numpy as np
from ._extension import engine as _engine


if not hasattr(_engine, "dopri_integrate"):  # an extension built before the integrator's bindings
    raise ImportError("fixedtime._engine has no dopri_integrate: the compiled extension is older than the "
                      "package's sources; rebuild it (pip install -e . or pip install .)")

_CODES = _engine.dopri_codes()
ADAPT_OK = _CODES["ADAPT_OK"]
ADAPT_MIN_STEP = _CODES["ADAPT_MIN_STEP"]
ADAPT_MAX_STEPS = _CODES["ADAPT_MAX_STEPS"]
ADAPT_NONFINITE = _CODES["ADAPT_NONFINITE"]
ADAPT_BOUND = _CODES["ADAPT_BOUND"]
ADAPT_STATUS = ("ok", "min_step", "max_steps", "nonfinite", "bound")

SYS_FIXED_TIME = _CODES["SYS_FIXED_TIME"]
SYS_OSCILLATOR = _CODES["SYS_OSCILLATOR"]
SYS_CLOSED_LOOP = _CODES["SYS_CLOSED_LOOP"]
SYS_REDUCED = _CODES["SYS_REDUCED"]

# ---- closed-loop layouts ------------------------------------------------------
# p: [reference (8) | disturbance (5) | plant params (P1) | model params (P2) | gains (G)]
# ip: [pcode, mcode, ccode, n, nx, P1, P2, G, norm (0: 2-norm, 1: max), no, options (no)]
REF_KEYS = ("A", "W1", "W2", "P2", "DA", "DB", "DDA", "DDB")
DIST_KEYS = ("S1", "C2", "W2", "HF", "HW")
assert len(REF_KEYS) == _CODES["NREF"] and len(DIST_KEYS) == _CODES["NDIST"]

NRES = _CODES["NRES"]


def w_size(code, ip) -> int:
    """Doubles of scratch ``w`` that system ``code`` with integer row ``ip`` needs."""
    return int(_engine.dopri_w_size(int(code), np.ascontiguousarray(ip, dtype=np.int64)))


def integrate(code, p, ip, w, t0, t1, x0, rtol, atol, h_min, h_max, max_steps, bound, nb, level,
              save_every=0, max_saved=0):
    """Integrate system ``code`` from (t0, x0) to t1 at (rtol, atol), steps in
    [h_min, h_max], at most ``max_steps`` step attempts.

    Returns (res, x_end, path): res = [status, t_end, accepted steps, rejected
    steps, smallest accepted step (the final step, cut to land on t1,
    excluded), settle time (the time after which the monitored quantity stays
    <= level up to t_end, located on the dense output; inf if it is above at
    t_end), peak of the report slot over accepted points, last accepted time
    above the level, largest accepted step, saved rows]; path holds (t,
    monitored value, report slot) at the start and every ``save_every``
    accepted steps (0: none), at most ``max_saved`` rows. ``w`` is the
    system's scratch (at least :func:`w_size` doubles)."""
    x = np.array(x0, dtype=np.float64, copy=True).ravel()
    res = np.zeros(NRES)
    path = np.zeros((max(int(max_saved), 0), 3))
    _engine.dopri_integrate(int(code), np.ascontiguousarray(p, dtype=np.float64),
                            np.ascontiguousarray(ip, dtype=np.int64), w, float(t0), float(t1), x, float(rtol),
                            float(atol), float(h_min), float(h_max), int(max_steps), float(bound), int(nb),
                            float(level), int(save_every), res, path)
    return res, x, path[:int(res[9])]


def rhs_once(code, t, x, p, ip, w):
    """f(t, x) of system ``code``: (ok, dx, report slot)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    dx = np.zeros(x.size)
    ok = _engine.dopri_rhs(int(code), float(t), x, np.ascontiguousarray(p, dtype=np.float64),
                           np.ascontiguousarray(ip, dtype=np.int64), w, dx)
    return ok, dx, float(w[0])


def monitor(code, t, x, p, ip, w) -> float:
    """The monitored quantity of system ``code`` at (t, x)."""
    return _engine.dopri_monitor(int(code), float(t), np.ascontiguousarray(x, dtype=np.float64),
                                 np.ascontiguousarray(p, dtype=np.float64), np.ascontiguousarray(ip, dtype=np.int64),
                                 w)


def dense_once(y0, y1, h, K, theta):
    """The 4th-order dense output at t_old + theta h of one step y0 -> y1 of
    length h with stage slopes K (7, dim)."""
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    out = np.empty(y0.size)
    _engine.dopri_dense(y0, np.ascontiguousarray(y1, dtype=np.float64), float(h),
                        np.ascontiguousarray(K, dtype=np.float64), float(theta), out)
    return out
