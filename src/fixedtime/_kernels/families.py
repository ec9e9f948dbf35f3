"""The compiled plant families and control laws behind one interface each, and
the names under which the kernels are specialised to them.

A kernel body (the closed loop, the real-time tick, the batch loop, the
continuous-time right-hand side) is written once, as a plain function that
calls three module globals:

``_PLANT_ACCEL(pp, n, q, dq, tau, dist, gs, M, C, G, rhs, out, work, tw)``
    the true plant's acceleration M(q)^-1 (tau + d - C dq - G) into ``out``;
    False when it cannot be formed (a mass matrix that is not positive
    definite), see :func:`fixedtime._kernels.linalg.spd_solve`;
``_MODEL_BIAS(mp, n, q, dq, M0, C0, G0, b0, tw)``
    the nominal model's M0(q) and b0 = C0(q, dq) dq + G0(q), the two things a
    control law needs from its model;
``_LAW(cg, co, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)``
    the control law: tau and dxc at time t, returns ||sigma|| (-1 without one).

:func:`fixedtime._cache.specialise` makes one compiled copy of a body per
(plant family, model family, law) with those names bound, on first use, and
caches it. A paper-case FTNSM run therefore compiles the two-link arm and the
FTNSM law and nothing else (and FTNSM's implicit discretisation only when an
option row asks for it); a Panda run compiles the tree family. Before,
one kernel switched on integer codes at run time, so every run compiled every
family and every law: minutes on a new machine, growing with each family.

The functions here are small adapters: each forwards to the family's own code
(``plants._compiled``, ``_kernels.tree``, the ``controllers`` modules) and is
inlined into the kernel at the Numba level (``inline="always"``). The large
pieces they call (the control laws, the n-link and tree dynamics) are compiled
once as functions of their own and inlined by LLVM (``forceinline``), so their
code is typed once however many kernels use them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._cache import specialise
from ..controllers.anftsmc import ANFTSMC_CODE, anftsmc_law
from ..controllers.ctc import CTC_CODE, ctc_law
from ..controllers.ftnsm import FTNSM_CODE, AdaptiveFTNSM, ftnsm_law
from ..plants._compiled import PLANT_NLINK, PLANT_TREE, PLANT_TREE_SHARED, PLANT_TWOLINK, nlink_mcg, twolink_mcg
from .linalg import spd_solve
from .tree import TREE_HEADER, TREE_STRIDE, tree_mb, tree_memo_store, tree_memo_take


@njit(cache=True, inline="always")
def _forces(n, tau, dist, gs, dq, C, G, rhs):
    """rhs = tau + d - G - C dq (this order of operations, bit for bit)."""
    for i in range(n):
        s = tau[i] + dist[gs, i] - G[i]
        for j in range(n):
            s -= C[i, j] * dq[j]
        rhs[i] = s


@njit(cache=True, inline="always")
def _cdq_g(n, dq, C0, G0, b0):
    """b0 = G0 + C0 dq."""
    for i in range(n):
        s = G0[i]
        for j in range(n):
            s += C0[i, j] * dq[j]
        b0[i] = s


# ---- true plant: acceleration -------------------------------------------------------

@njit(cache=True, inline="always")
def accel_twolink(pp, n, q, dq, tau, dist, gs, M, C, G, rhs, out, work, tw):
    twolink_mcg(pp, q, dq, M, C, G)
    _forces(n, tau, dist, gs, dq, C, G, rhs)
    return spd_solve(M, rhs, out, work)


@njit(cache=True, inline="always")
def accel_nlink(pp, n, q, dq, tau, dist, gs, M, C, G, rhs, out, work, tw):
    nlink_mcg(pp, q, dq, M, C, G)
    _forces(n, tau, dist, gs, dq, C, G, rhs)
    return spd_solve(M, rhs, out, work)


@njit(cache=True, inline="always")
def accel_tree(pp, n, q, dq, tau, dist, gs, M, C, G, rhs, out, work, tw):
    tree_mb(pp, q, dq, M, rhs, tw)
    for i in range(n):
        rhs[i] = tau[i] + dist[gs, i] - rhs[i]
    return spd_solve(M, rhs, out, work)


@njit(cache=True, inline="always")
def accel_tree_shared(pp, n, q, dq, tau, dist, gs, M, C, G, rhs, out, work, tw):
    """The tree plant whose model is itself with its inertial parameters scaled by
    k = pp[-1] (family PLANT_TREE_SHARED): M and b from the model's evaluation at
    this state when there was one (the memo), else the tree evaluated here."""
    if not tree_memo_take(n, q, dq, pp[TREE_HEADER + TREE_STRIDE * n], M, rhs, tw):
        tree_mb(pp, q, dq, M, rhs, tw)
    for i in range(n):
        rhs[i] = tau[i] + dist[gs, i] - rhs[i]
    return spd_solve(M, rhs, out, work)


# ---- nominal model: M0 and b0 = C0 dq + G0 -----------------------------------------

@njit(cache=True, inline="always")
def bias_twolink(mp, n, q, dq, M0, C0, G0, b0, tw):
    twolink_mcg(mp, q, dq, M0, C0, G0)
    _cdq_g(n, dq, C0, G0, b0)


@njit(cache=True, inline="always")
def bias_nlink(mp, n, q, dq, M0, C0, G0, b0, tw):
    nlink_mcg(mp, q, dq, M0, C0, G0)
    _cdq_g(n, dq, C0, G0, b0)


@njit(cache=True, inline="always")
def bias_tree(mp, n, q, dq, M0, C0, G0, b0, tw):
    tree_mb(mp, q, dq, M0, b0, tw)


@njit(cache=True, inline="always")
def bias_tree_memo(mp, n, q, dq, M0, C0, G0, b0, tw):
    """The tree model of family PLANT_TREE_SHARED: evaluated, then kept in the memo
    for the plant's evaluation at the same state."""
    tree_mb(mp, q, dq, M0, b0, tw)
    tree_memo_store(n, q, dq, M0, b0, tw)


# ---- control laws ---------------------------------------------------------------------

@njit(cache=True, inline="always")
def law_ftnsm_implicit(cg, co, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    return ftnsm_law(n, cg, co, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)


@njit(cache=True, inline="always")
def _implicit_not_compiled(n, g, o, h, Rddq, gi, xc, M0, b0, tau, dxc, W, chi, chid, nsig, Gm, phi_norm, K):
    """Stands for the implicit update in the explicit-only copy of the law; the
    kernels pick the copy with the update whenever an option row asks for it,
    so this is never reached. Were it reached, the command is not finite and
    the run stops with status non-finite instead of silently running explicit."""
    for i in range(n):
        tau[i] = math.nan
    dxc[0] = math.nan
    dxc[1] = math.nan
    return math.nan


# FTNSM without its implicit discretisation: the law most runs use, compiled without the
# implicit solver (a fifth of the law's compile time)
ftnsm_law_explicit = specialise(getattr(ftnsm_law, "py_func", ftnsm_law), "ftnsm_law_explicit",
                                {"forceinline": True, "_nrt": False}, _ftnsm_implicit=_implicit_not_compiled)


@njit(cache=True, inline="always")
def law_ftnsm(cg, co, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    return ftnsm_law_explicit(n, cg, co, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)


@njit(cache=True, inline="always")
def law_anftsmc(cg, co, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    return anftsmc_law(n, cg, co, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W)


@njit(cache=True, inline="always")
def law_ctc(cg, co, n, t, h, q, dq, Rq, Rdq, Rddq, gi, xc, M0, b0, tau, dxc, W):
    return ctc_law(n, cg, co, h, q, dq, Rq, Rdq, Rddq, gi, M0, b0, tau, W)


PLANTS = {PLANT_TWOLINK: ("twolink", accel_twolink, bias_twolink),
          PLANT_NLINK: ("nlink", accel_nlink, bias_nlink),
          PLANT_TREE: ("tree", accel_tree, bias_tree),
          PLANT_TREE_SHARED: ("tree_shared", accel_tree_shared, bias_tree_memo)}
LAWS = {FTNSM_CODE: ("ftnsm", law_ftnsm),
        ANFTSMC_CODE: ("anftsmc", law_anftsmc),
        CTC_CODE: ("ctc", law_ctc)}
#: the laws with an implicit discretisation: the copy that has it
IMPLICIT_LAWS = {FTNSM_CODE: ("ftnsm_implicit", law_ftnsm_implicit)}
_DISC = list(AdaptiveFTNSM.OPTIONS).index("discretization")
_IMPLICIT = AdaptiveFTNSM.OPTIONS["discretization"].index("implicit")


def needs_implicit(ccode, co) -> bool:
    """Whether law ``ccode`` with option codes ``co`` (one row, or one row per
    run of a batch) needs the copy with the implicit discretisation."""
    if int(ccode) not in IMPLICIT_LAWS:
        return False
    co = np.asarray(co)
    return co.shape[-1] > _DISC and bool((co[..., _DISC] == _IMPLICIT).any())


def share_tree_model(pcode, pp, mcode, mp):
    """(pcode, pp, mcode) for the loop: a tree plant whose model is the same tree
    with every inertial parameter scaled by one k (in every row of a batch, each row
    its own k) becomes family PLANT_TREE_SHARED, its parameters followed by k, the
    model keeping its own; anything else is returned unchanged.

    With the model evaluated at the plant's state (a continuous controller at every
    RK stage, a sampled one at its ticks, no measurement noise) the plant then reuses
    that evaluation: a stage-hold Panda step evaluates the tree four times instead of
    eight. The plant's M and b become M0 / k and b0 / k, equal to its own to round-off."""
    from .tree import scaled_copy_factor

    if int(pcode) != PLANT_TREE or int(mcode) != PLANT_TREE:
        return pcode, pp, mcode
    pp = np.asarray(pp, dtype=np.float64)
    mp = np.asarray(mp, dtype=np.float64)
    if pp.ndim == 1:
        k = scaled_copy_factor(pp, mp)
        if k is None:
            return pcode, pp, mcode
        return PLANT_TREE_SHARED, np.append(pp, k), PLANT_TREE_SHARED
    if mp.ndim != 2 or mp.shape[0] != pp.shape[0]:
        return pcode, pp, mcode
    ks = [scaled_copy_factor(a, b) for a, b in zip(pp, mp)]
    if any(k is None for k in ks):
        return pcode, pp, mcode
    return PLANT_TREE_SHARED, np.ascontiguousarray(np.column_stack([pp, ks])), PLANT_TREE_SHARED


def plant_family(code):
    """(name, accel, bias) of plant family ``code``; ValueError for an unknown code."""
    try:
        return PLANTS[int(code)]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"unknown compiled plant family code {code!r}; known: {sorted(PLANTS)}") from None


def control_law(code, implicit=False):
    """(name, law) of the compiled control law ``code`` (with ``implicit``, the
    copy that has the implicit discretisation); ValueError for an unknown code."""
    try:
        if implicit and int(code) in IMPLICIT_LAWS:
            return IMPLICIT_LAWS[int(code)]
        return LAWS[int(code)]
    except (KeyError, TypeError, ValueError):
        raise ValueError(f"unknown compiled control law code {code!r}; known: {sorted(LAWS)}") from None


def loop_bindings(pcode, mcode, ccode, implicit=False):
    """The suffix naming one specialisation and the globals it binds."""
    pname, accel, _ = plant_family(pcode)
    mname, _, bias = plant_family(mcode)
    lname, law = control_law(ccode, implicit)
    return f"{pname}_{mname}_{lname}", {"_PLANT_ACCEL": accel, "_MODEL_BIAS": bias, "_LAW": law}
