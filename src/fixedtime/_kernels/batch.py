"""Batches of closed-loop runs: one loop over samples, compiled per family, twice.

Every run shares the reference/disturbance grid (time-only terms are computed
once for the whole batch) and differs in its rows of the parameter arrays.

The loop has one source, the template :func:`_many`, compiled per plant family,
model family and control law (like the single-run loop, see
:mod:`fixedtime._kernels.families`) into two kernels by :func:`batch_kernel`:

* ``parallel=True``: ``prange`` spreads the samples over Numba's threads;
* serial, without the threading layer and with the GIL released (``prange`` is
  plain ``range`` when ``parallel`` is off). Chunks handed to an executor run
  it, because each worker (process or thread) is already one unit of
  parallelism, because a forked worker must not touch GNU OpenMP that its
  parent already used (libgomp aborts the child), and because ``nogil`` lets a
  thread pool run chunks truly in parallel.

Numba's on-disk cache files a function under its qualified name and first line,
and its index key holds the signature and the bytecode but not the compile
flags or the bound globals: every kernel is therefore a copy under its own name
(``simulate_many__<family>`` and ``simulate_many_serial__<family>``).
"""

from __future__ import annotations

import functools

from numba import prange

from .._cache import specialise
from .families import loop_bindings
from .loop import simulate_one_kernel

_SIMULATE_ONE = None  # bound per specialisation


def _many(pcode, PP, mcode, MP, ccode, CG, CO, n, nx,
          ref_q, ref_dq, ref_ddq, dist,
          Q0, DQ0, XC0, t0, dt, N,
          hold, every, delay, tau_lim, anti_windup,
          std_q, std_dq, quant, seeds, noisy, bound,
          save_every, OQ, ODQ, OTAU, OXC, OSIG,
          do_metrics, w0, w1, tols, sig_band, OM, status, klast):
    B = Q0.shape[0]
    for b in prange(B):
        st, kl = _SIMULATE_ONE(pcode, PP[b], mcode, MP[b], ccode, CG[b], CO[b], n, nx,
                               ref_q, ref_dq, ref_ddq, dist,
                               Q0[b], DQ0[b], XC0[b], t0, dt, N,
                               hold, every, delay, tau_lim, anti_windup,
                               std_q, std_dq, quant, seeds[b], noisy, bound,
                               save_every, OQ[b], ODQ[b], OTAU[b], OXC[b], OSIG[b],
                               do_metrics, w0, w1, tols, sig_band, OM[b])
        status[b] = st
        klast[b] = kl


@functools.cache
def batch_kernel(pcode, mcode, ccode, serial=False, implicit=False):
    """The compiled :func:`_many` for one plant family, model family and law:
    parallel over samples, or (``serial``) one thread with the GIL released;
    ``implicit``: the law's copy with its implicit discretisation."""
    suffix, _ = loop_bindings(pcode, mcode, ccode, implicit)
    one = simulate_one_kernel(pcode, mcode, ccode, compiled=True, implicit=implicit)
    if serial:
        return specialise(_many, "simulate_many_serial__" + suffix, {"nogil": True}, _SIMULATE_ONE=one)
    return specialise(_many, "simulate_many__" + suffix, {"parallel": True}, _SIMULATE_ONE=one)
