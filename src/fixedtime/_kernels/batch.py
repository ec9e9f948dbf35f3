"""Batches of closed-loop runs: one ``prange`` over samples.

Every run shares the reference/disturbance grid (time-only terms are computed
once for the whole batch) and differs in its rows of the parameter arrays.

``simulate_many_serial`` is the same loop without Numba's threading layer and
with the GIL released: chunks handed to an executor run it, because each
worker (process or thread) is already one unit of parallelism, because a
forked worker must not touch GNU OpenMP that its parent already used (libgomp
aborts the child), and because ``nogil`` lets a thread pool run chunks truly in
parallel.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .loop import simulate_one


@njit(cache=True, parallel=True)
def simulate_many(pcode, PP, mcode, MP, ccode, CG, CO, n, nx,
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


@njit(cache=True, nogil=True)
def simulate_many_serial(pcode, PP, mcode, MP, ccode, CG, CO, n, nx,
                         ref_q, ref_dq, ref_ddq, dist,
                         Q0, DQ0, XC0, t0, dt, N,
                         hold, every, delay, tau_lim, anti_windup,
                         std_q, std_dq, quant, seeds, noisy, bound,
                         save_every, OQ, ODQ, OTAU, OXC, OSIG,
                         do_metrics, w0, w1, tols, sig_band, OM, status, klast):
    B = Q0.shape[0]
    for b in range(B):
        st, kl = simulate_one(pcode, PP[b], mcode, MP[b], ccode, CG[b], CO[b], n, nx,
                              ref_q, ref_dq, ref_ddq, dist,
                              Q0[b], DQ0[b], XC0[b], t0, dt, N,
                              hold, every, delay, tau_lim, anti_windup,
                              std_q, std_dq, quant, seeds[b], noisy, bound,
                              save_every, OQ[b], ODQ[b], OTAU[b], OXC[b], OSIG[b],
                              do_metrics, w0, w1, tols, sig_band, OM[b])
        status[b] = st
        klast[b] = kl
