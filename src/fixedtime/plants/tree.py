"""Parameters of the compiled kinematic-tree plant family, from a Pinocchio model.

:func:`tree_params` packs a fixed-base Pinocchio model of revolute and
prismatic joints (after joint locking) into the float array that the compiled
loop reads for plant code ``PLANT_TREE`` (layout in
:mod:`fixedtime._kernels.tree`). :class:`TreeDynamics` evaluates the compiled
M(q), C(q, dq) dq + G(q), G(q), the Coriolis matrix C(q, dq) and the forward
dynamics from Python, on
preallocated scratch.
"""

from __future__ import annotations

import numpy as np

_REVOLUTE = {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
_PRISMATIC = {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}


def tree_params(model) -> np.ndarray:
    """The compiled-tree parameter array of a Pinocchio ``model`` (or of a
    :class:`~fixedtime.plants.pinocchio.PinocchioRobot`, whose model it uses).

    Gravity, link masses, centres of mass, rotational inertias and the joint
    armature are read from the model as it is (a robot's mass and inertia
    scales are already in it). Joints other than one-axis revolute or
    prismatic ones raise ValueError.
    """
    from .._kernels.tree import TREE_HEADER, TREE_STRIDE

    if hasattr(model, "_model") and hasattr(model, "n_dof"):  # a PinocchioRobot
        model = model._model
    import pinocchio as pin

    n = model.nv
    if model.nq != n or n < 1:
        raise ValueError(f"model: the tree needs one coordinate per joint and at least one joint "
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
        if kind not in _REVOLUTE and kind not in _PRISMATIC:
            raise ValueError(f"model: joint {model.names[i]!r} is a {kind}; the compiled tree takes "
                             "revolute and prismatic joints only")
        k = jm.idx_v
        if k != i - 1:
            raise ValueError("model: joint velocities are not in joint order")
        # the joint's motion subspace S in its own frame: its velocity when only it moves
        v = np.zeros(n)
        v[k] = 1.0
        pin.forwardKinematics(model, data, q0, v)
        S = data.v[i]
        if kind in _REVOLUTE:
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
        from .._kernels.tree import tree_param_size, tree_work_size

        p = np.ascontiguousarray(params, dtype=np.float64)
        n = int(p[0]) if p.size else 0
        if n < 1 or p.size != tree_param_size(n):
            raise ValueError(f"params: not a tree parameter array (size {p.size}, n {n})")
        self.params = p
        self.n_dof = n
        self._w = np.zeros(tree_work_size(n))
        self._M = np.empty((n, n))
        self._b = np.empty(n)
        self._L = np.empty((n, n))

    def mass_matrix(self, q):
        from .._kernels.tree import tree_mass

        M = np.empty((self.n_dof, self.n_dof))
        tree_mass(self.params, np.asarray(q, dtype=np.float64), M, self._w)
        return M

    def bias(self, q, dq):
        from .._kernels.tree import tree_bias

        b = np.empty(self.n_dof)
        tree_bias(self.params, np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64), b, self._w)
        return b

    def gravity(self, q):
        return self.bias(q, np.zeros(self.n_dof))

    def coriolis_matrix(self, q, dq):
        """C(q, dq): C dq is the Coriolis part of :meth:`bias` and dM/dt - 2 C
        is skew-symmetric (the Christoffel matrix, as Pinocchio's
        ``computeCoriolisMatrix``)."""
        from .._kernels.tree_coriolis import tree_coriolis

        n = self.n_dof
        if not hasattr(self, "_cw"):
            self._cw = (np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6)),
                        np.empty((n, 6, 6)), np.empty((5, 6)))
        C = np.empty((n, n))
        tree_coriolis(self.params, np.ascontiguousarray(q, dtype=np.float64),
                      np.ascontiguousarray(dq, dtype=np.float64), C, *self._cw)
        return C

    def forward_dynamics(self, q, dq, tau):
        from .._kernels.tree import tree_forward

        out = np.empty(self.n_dof)
        ok = tree_forward(self.params, np.asarray(q, dtype=np.float64), np.asarray(dq, dtype=np.float64),
                          np.asarray(tau, dtype=np.float64), out, self._M, self._b, self._L, self._w)
        if not ok:
            raise np.linalg.LinAlgError("mass matrix is not positive definite")
        return out


__all__ = ["tree_params", "TreeDynamics"]
