"""Dispatch of the compiled control laws on the controller code."""

from __future__ import annotations

from numba import njit

from .anftsmc import ANFTSMC_CODE, anftsmc_law
from .ctc import ctc_law
from .ftnsm import FTNSM_CODE, ftnsm_law


@njit(cache=True, inline="always")
def control_law(code, g, o, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    """tau and dxc of controller ``code`` at one instant; returns the norm of
    its sliding variable (-1 for controllers without one).

    ``h`` is the control period of a sampled controller (the time its command
    is held and its state advanced over), 0.0 for a controller evaluated
    continuously; a law that discretises itself (FTNSM ``discretization=
    "implicit"``) needs it, the others ignore it.

    The reference is row ``gi`` of the grid arrays Rq, Rdq, Rddq and W is an
    (8, n) scratch array: whole arrays and indices, never views, because a
    view costs a reference-count round trip per call in the inner loop."""
    if code == FTNSM_CODE:
        return ftnsm_law(n, g, o, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)
    if code == ANFTSMC_CODE:
        return anftsmc_law(n, g, o, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)
    return ctc_law(n, g, o, h, q, dq, Rq, Rdq, Rddq, gi, M0, b0, tau, W)
