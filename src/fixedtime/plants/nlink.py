"""An n-link planar arm with point masses at the link ends and rotor inertia."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._validate import finite_float, integer, vector
from .base import PlantBase
from ._compiled import PLANT_NLINK, mcg


@dataclass(frozen=True)
class NLinkPlanarArm(PlantBase):
    """Planar serial arm of ``n`` revolute joints (SI units).

    masses  : point mass at the end of each link [kg], > 0
    lengths : link lengths [m], > 0
    inertias: rotor / armature inertia of each joint [kg m^2], >= 0 (diagonal of M)
    g       : gravity [m/s^2]; angles from the horizontal, as the paper's arm

    For n = 2 it is the paper's :class:`TwoLinkArm` exactly.
    """

    masses: tuple
    lengths: tuple
    inertias: tuple = None
    g: float = 9.81
    n_dof: int = field(init=False)

    def __post_init__(self):
        m = np.asarray(self.masses, dtype=np.float64).ravel()
        n = m.size
        if n < 1:
            raise ValueError("masses must list at least one link")
        m = vector("masses", m, n, positive=True)
        length = vector("lengths", self.lengths, n, positive=True)
        J = vector("inertias", 0.0 if self.inertias is None else self.inertias, n, nonnegative=True)
        object.__setattr__(self, "masses", tuple(m))
        object.__setattr__(self, "lengths", tuple(length))
        object.__setattr__(self, "inertias", tuple(J))
        object.__setattr__(self, "g", finite_float("g", self.g))
        object.__setattr__(self, "n_dof", n)

    @classmethod
    def uniform(cls, n: int, mass=1.0, length=0.5, inertia=0.0, g=9.81) -> "NLinkPlanarArm":
        n = integer("n (number of links)", n, minimum=1)
        return cls((mass,) * n, (length,) * n, (inertia,) * n, g)

    def scaled(self, mass=1.0, inertia=1.0) -> "NLinkPlanarArm":
        """A copy with all masses and rotor inertias multiplied by the factors."""
        mass = finite_float("mass factor", mass, positive=True)
        inertia = finite_float("inertia factor", inertia, nonnegative=True)
        return NLinkPlanarArm(tuple(np.multiply(self.masses, mass)), self.lengths,
                              tuple(np.multiply(self.inertias, inertia)), self.g)

    def kernel_spec(self):
        n = self.n_dof
        p = np.concatenate([[float(n), self.g], self.masses, self.lengths, self.inertias])
        return PLANT_NLINK, p

    def _mcg(self, q, dq):
        q = self._state("q", q)
        dq = self._state("dq", dq)
        return mcg(PLANT_NLINK, self.kernel_spec()[1], q, dq, self.n_dof)

    def mass_matrix(self, q):
        return self._mcg(q, np.zeros(self.n_dof))[0]

    def coriolis(self, q, dq):
        return self._mcg(q, dq)[1]

    def gravity(self, q):
        return self._mcg(q, np.zeros(self.n_dof))[2]
