"""Parameters of the compiled kinematic-tree plant family, from a Pinocchio model.

:func:`tree_params` packs a fixed-base Pinocchio model of revolute and
prismatic joints (after joint locking) into the float array that the C engine
reads for plant code ``PLANT_TREE`` (its layout is documented in
``src/fixedtime/c/ft_tree.h``). :class:`TreeDynamics` evaluates the engine's
M(q), C(q, dq) dq + G(q), G(q), the Coriolis matrix C(q, dq) and the forward
dynamics from Python, on preallocated scratch.
"""

from __future__ import annotations

import numpy as np

from .._extension import engine as _engine

#: the row layout of ft_tree.h: n and gravity, then TREE_STRIDE values per joint
TREE_HEADER = 4
TREE_STRIDE = 28
#: per joint, the inertial parameters (mass, h, I_o, armature) in a joint's 28 values
TREE_INERTIAL = (17, 28)

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
#: continuous (unbounded revolute) joints: Pinocchio gives them two coordinates (cos, sin)
#: for one velocity; the tree packs them as revolute joints whose coordinate is the angle
_CONTINUOUS = {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


def tree_params(model) -> np.ndarray:
    """The compiled-tree parameter array of a Pinocchio ``model`` (or of a
    :class:`~fixedtime.plants.pinocchio.PinocchioRobot`, whose model it uses).

    Gravity, link masses, centres of mass, rotational inertias and the joint
    armature are read from the model as it is (a robot's mass and inertia
    scales are already in it). Continuous joints are packed as revolute
    ones: the tree's coordinate of such a joint is its angle (Pinocchio's
    configuration holds its cosine and sine). Joints other than one-axis
    revolute, continuous or prismatic ones raise ValueError.
    """
    if hasattr(model, "_model") and hasattr(model, "n_dof"):  # a PinocchioRobot
        model = model._model
    import pinocchio as pin

    n = model.nv
    if n < 1 or any(model.joints[i].nv != 1 for i in range(1, model.njoints)):
        raise ValueError(f"model: the tree needs one degree of freedom per joint and at least one joint "
                         f"(nq = {model.nq}, nv = {n})")
    p = np.zeros(TREE_HEADER + TREE_STRIDE * n)
    p[0] = n
    p[1:4] = np.asarray(model.gravity.linear, dtype=np.float64)
    data = model.createData()
    q0 = pin.neutral(model)
    arm = np.asarray(model.armature, dtype=np.float64).reshape(-1)
    if arm.size != n:
        arm = np.zeros(n)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        kind = jm.shortname()
        if kind not in _REVOLUTE and kind not in _CONTINUOUS and kind not in _PRISMATIC:
            raise ValueError(f"model: joint {model.names[i]!r} is a {kind}; the compiled tree takes "
                             "revolute, continuous and prismatic joints only")
        k = jm.idx_v
        if k != i - 1:
            raise ValueError("model: joint velocities are not in joint order")
        # the joint's motion subspace S in its own frame: its velocity when only it moves
        # (at the neutral configuration: angle 0, (cos, sin) = (1, 0) for a continuous joint)
        v = np.zeros(n)
        v[k] = 1.0
        pin.forwardKinematics(model, data, q0, v)
        S = data.v[i]
        if kind in _REVOLUTE or kind in _CONTINUOUS:
            axis = np.asarray(S.angular, dtype=np.float64)
            jtype = 0.0
        else:
            axis = np.asarray(S.linear, dtype=np.float64)
            jtype = 1.0
        Y = model.inertias[i]
        m = float(Y.mass)
        c = np.asarray(Y.lever, dtype=np.float64)
        Ic = np.asarray(Y.inertia, dtype=np.float64)
        Io = Ic + m * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
        X = model.jointPlacements[i]
        b = TREE_HEADER + TREE_STRIDE * k
        p[b] = model.parents[i] - 1
        p[b + 1] = jtype
        p[b + 2:b + 11] = np.asarray(X.rotation, dtype=np.float64).reshape(-1)
        p[b + 11:b + 14] = np.asarray(X.translation, dtype=np.float64)
        p[b + 14:b + 17] = axis
        p[b + 17] = m
        p[b + 18:b + 21] = m * c
        p[b + 21:b + 27] = (Io[0, 0], Io[0, 1], Io[0, 2], Io[1, 1], Io[1, 2], Io[2, 2])
        p[b + 27] = arm[k]
    if not np.isfinite(p).all():
        raise ValueError("model: non-finite inertial or placement parameters")
    return p


class TreeDynamics:
    """The compiled tree dynamics of a parameter array, callable from Python.

    Each call returns a fresh array; the scratch is allocated once here."""

    def __init__(self, params):
        p = np.ascontiguousarray(params, dtype=np.float64)
        n = int(p[0]) if p.size and np.isfinite(p[0]) and 1 <= p[0] <= 4096 else 0
        if n < 1 or p.ndim != 1 or p.size != _engine.tree_param_size(n):
            raise ValueError(f"params: not a tree parameter array (size {p.size}, n {n})")
        self.params = p
        self.n_dof = n
        self._w = np.zeros(_engine.tree_work_size(n))
        self._M = np.empty((n, n))
        self._b = np.empty(n)
        self._L = np.empty((n, n))

    def mass_matrix(self, q):
        M = np.empty((self.n_dof, self.n_dof))
        _engine.tree_mass(self.params, np.ascontiguousarray(q, dtype=np.float64), M, self._w)
        return M

    def bias(self, q, dq):
        b = np.empty(self.n_dof)
        _engine.tree_bias(self.params, np.ascontiguousarray(q, dtype=np.float64),
                          np.ascontiguousarray(dq, dtype=np.float64), b, self._w)
        return b

    def gravity(self, q):
        return self.bias(q, np.zeros(self.n_dof))

    def coriolis_matrix(self, q, dq):
        """C(q, dq): C dq is the Coriolis part of :meth:`bias` and dM/dt - 2 C
        is skew-symmetric (the Christoffel matrix, as Pinocchio's
        ``computeCoriolisMatrix``)."""
        n = self.n_dof
        if not hasattr(self, "_cw"):
            self._cw = np.empty(_engine.tree_coriolis_work_size(n))
        C = np.empty((n, n))
        _engine.tree_coriolis(self.params, np.ascontiguousarray(q, dtype=np.float64),
                              np.ascontiguousarray(dq, dtype=np.float64), C, self._cw)
        return C

    def forward_dynamics(self, q, dq, tau):
        out = np.empty(self.n_dof)
        ok = _engine.tree_forward(self.params, np.ascontiguousarray(q, dtype=np.float64),
                                  np.ascontiguousarray(dq, dtype=np.float64), np.ascontiguousarray(tau, dtype=np.float64),
                                  out, self._M, self._b, self._L, self._w)
        if not ok:
            raise np.linalg.LinAlgError("mass matrix is not positive definite")
        return out


def scaled_copy_factor(pp, mp, rtol=1e-13):
    """k > 0 when the tree ``mp`` is the tree ``pp`` with every inertial parameter
    (mass, first moment, inertia, armature) multiplied by one k, to ``rtol`` of each
    joint's largest inertial parameter, and all else (structure, placements, axes,
    gravity) equal; None otherwise. Called once per simulation."""
    pp = np.asarray(pp, dtype=np.float64)
    mp = np.asarray(mp, dtype=np.float64)
    if pp.ndim != 1 or pp.shape != mp.shape or pp.size < TREE_HEADER or not pp[0] >= 1:
        return None
    n = int(pp[0])
    if pp.size != TREE_HEADER + TREE_STRIDE * n:
        return None
    joints_p = pp[TREE_HEADER:].reshape(n, TREE_STRIDE)
    joints_m = mp[TREE_HEADER:].reshape(n, TREE_STRIDE)
    a, b = TREE_INERTIAL
    if not (np.array_equal(pp[:TREE_HEADER], mp[:TREE_HEADER])
            and np.array_equal(joints_p[:, :a], joints_m[:, :a])):
        return None
    ip, im = joints_p[:, a:b], joints_m[:, a:b]
    mass_p = ip[:, 0].sum()
    if not (mass_p > 0.0 and np.isfinite(ip).all() and np.isfinite(im).all()):
        return None
    k = float(im[:, 0].sum() / mass_p)
    if not (k > 0.0 and np.isfinite(k)):
        return None
    scale = np.abs(ip).max(axis=1, keepdims=True)
    if not (np.abs(im - k * ip) <= rtol * scale).all():
        return None
    return k


def share_tree_model(pcode, pp, mcode, mp):
    """(pcode, pp, mcode) for the engine: a tree plant whose model is the same tree
    with every inertial parameter scaled by one k (in every row of a batch, each row
    its own k) becomes family PLANT_TREE_SHARED, its parameters followed by k, the
    model keeping its own; anything else is returned unchanged.

    With the model evaluated at the plant's state (a continuous controller at every
    RK stage, a sampled one at its ticks, no measurement noise) the plant then reuses
    that evaluation: a stage-hold Panda step evaluates the tree four times instead of
    eight. The plant's M and b become M0 / k and b0 / k, equal to its own to round-off."""
    from ._compiled import PLANT_TREE, PLANT_TREE_SHARED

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


__all__ = ["tree_params", "TreeDynamics", "scaled_copy_factor", "share_tree_model"]
