"""Batches of closed-loop runs: one loop over samples, compiled twice.

Every run shares the reference/disturbance grid (time-only terms are computed
once for the whole batch) and differs in its rows of the parameter arrays.

The loop has one source, :func:`_many`, compiled into two kernels:

* ``simulate_many`` with ``parallel=True``: ``prange`` spreads the samples over
  Numba's threads;
* ``simulate_many_serial`` without the threading layer and with the GIL
  released (``prange`` is plain ``range`` when ``parallel`` is off). Chunks
  handed to an executor run it, because each worker (process or thread) is
  already one unit of parallelism, because a forked worker must not touch GNU
  OpenMP that its parent already used (libgomp aborts the child), and because
  ``nogil`` lets a thread pool run chunks truly in parallel.

Numba's on-disk cache files a function under its qualified name and first line,
and its index key holds the signature and the bytecode but not the compile
flags: ``njit`` applied twice to one function object would make the two kernels
overwrite and serve each other's machine code. The serial kernel is therefore
compiled from a renamed copy of the function (same code, its own cache entry).
"""

from __future__ import annotations

import types

from numba import njit, prange

from .loop import simulate_one


def _many(pcode, PP, mcode, MP, ccode, CG, CO, n, nx,
          ref_q, ref_dq, ref_ddq, dist,
          Q0, DQ0, XC0, t0, dt, N,
          hold, every, delay, tau_lim, anti_windup,
          std_q, std_dq, quant, seeds, noisy, bound,
          save_every, OQ, ODQ, OTAU, OXC, OSIG,
          do_metrics, w0, w1, tols, sig_band, OM, status, klast):
    B = Q0.shape[0]
    for b in prange(B):
        st, kl = simulate_one(pcode, PP[b], mcode, MP[b], ccode, CG[b], CO[b], n, nx,
                              ref_q, ref_dq, ref_ddq, dist,
                              Q0[b], DQ0[b], XC0[b], t0, dt, N,
                              hold, every, delay, tau_lim, anti_windup,
                              std_q, std_dq, quant, seeds[b], noisy, bound,
                              save_every, OQ[b], ODQ[b], OTAU[b], OXC[b], OSIG[b],
                              do_metrics, w0, w1, tols, sig_band, OM[b])
        status[b] = st
        klast[b] = kl


def _renamed(func, name):
    """A copy of ``func`` under another name (so another cache entry)."""
    code = func.__code__.replace(co_name=name, co_qualname=name)
    copy = types.FunctionType(code, func.__globals__, name, func.__defaults__, func.__closure__)
    copy.__qualname__ = name
    copy.__module__ = func.__module__
    copy.__doc__ = func.__doc__
    return copy


simulate_many = njit(cache=True, parallel=True)(_renamed(_many, "simulate_many"))
simulate_many_serial = njit(cache=True, nogil=True)(_renamed(_many, "simulate_many_serial"))
