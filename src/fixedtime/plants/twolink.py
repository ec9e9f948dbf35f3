"""The planar two-link manipulator of the paper, Section 4, eq. (25)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from .base import PlantBase
from ._compiled import PLANT_TWOLINK, mcg


@dataclass(frozen=True)
class TwoLinkParams:
    """Physical parameters of the two-link arm (SI units).

    m1, m2 : link masses [kg] (point masses at the link ends, as in (25))
    l1, l2 : link lengths [m]
    J1, J2 : rotor / armature inertias [kg m^2]; they enter only the diagonal of M
    g      : gravitational acceleration [m/s^2]; angles are measured from the
             horizontal, so gravity acts through cos q1 and cos(q1 + q2)
    """

    m1: float = 0.6
    m2: float = 1.8
    l1: float = 1.0
    l2: float = 0.8
    J1: float = 6.0
    J2: float = 6.0
    g: float = 9.81

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                raise TypeError(f"TwoLinkParams.{f.name} must be a real number, got {v!r}")
            if not math.isfinite(float(v)):
                raise ValueError(f"TwoLinkParams.{f.name} must be finite, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        for name in ("m1", "m2", "l1", "l2"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TwoLinkParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("J1", "J2"):
            if getattr(self, name) < 0:
                raise ValueError(f"TwoLinkParams.{name} must be >= 0, got {getattr(self, name)!r}")

    def as_array(self) -> np.ndarray:
        return np.array([self.m1, self.m2, self.l1, self.l2, self.J1, self.J2, self.g])


@dataclass(frozen=True)
class TwoLinkArm(PlantBase):
    """Planar two-link arm, eq. (25) of the paper.

    ``coriolis`` returns the Christoffel matrix
    ``C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]]`` with ``h = -m2 l1 l2 sin q2``,
    for which dM/dt - 2C is skew-symmetric. The paper prints
    ``Z = [[2h dq2, h dq2], [-h dq1, 0]]``; ``Z dq = C dq``, so every control law
    and the simulated motion are the same with either (:meth:`coriolis_printed`).
    """

    params: TwoLinkParams = TwoLinkParams()

    n_dof = 2

    def __post_init__(self):
        if not isinstance(self.params, TwoLinkParams):
            raise TypeError(f"params must be a TwoLinkParams, got {type(self.params).__name__}")

    # --- constructors -----------------------------------------------------
    @classmethod
    def paper_true(cls) -> "TwoLinkArm":
        """The simulated ("true") plant of Section 4: m1=0.6, m2=1.8, J1=J2=6."""
        return cls(TwoLinkParams())

    @classmethod
    def paper_nominal(cls) -> "TwoLinkArm":
        """The controllers' model of Section 4: m1=0.5, m2=1.5, J1=J2=5."""
        return cls(TwoLinkParams(m1=0.5, m2=1.5, J1=5.0, J2=5.0))

    def scaled(self, mass=None, inertia=None, **factors) -> "TwoLinkArm":
        """A copy with parameters multiplied by factors.

        ``mass`` multiplies both link masses (m1, m2) and ``inertia`` both rotor
        inertias (J1, J2), as :meth:`NLinkPlanarArm.scaled` and
        :meth:`~fixedtime.plants.pinocchio.PinocchioRobot.scaled` do; single
        parameters are named, e.g. ``scaled(m2=1.1)``."""
        from .._validate import finite_float

        names = [f.name for f in fields(TwoLinkParams)]
        bad = set(factors) - set(names)
        if bad:
            raise ValueError(f"unknown TwoLinkParams field(s) {sorted(bad)}; allowed: {names} "
                             "(or mass=, inertia= for both links)")
        f = {k: finite_float(f"scale factor of {k}", v, nonnegative=True) for k, v in factors.items()}
        for group, members in (("mass", ("m1", "m2")), ("inertia", ("J1", "J2"))):
            value = {"mass": mass, "inertia": inertia}[group]
            if value is None:
                continue
            both = [m for m in members if m in f]
            if both:
                raise ValueError(f"give {group}= or {', '.join(both)}=, not both")
            g = finite_float(f"{group} factor", value, nonnegative=True)
            f.update({m: g for m in members})
        return TwoLinkArm(replace(self.params, **{k: getattr(self.params, k) * v for k, v in f.items()}))

    def relative_to(self, model: "TwoLinkArm", **factors) -> "TwoLinkArm":
        """This (true) plant with each named parameter set to factor x ``model``'s
        value, the others kept: ``true.relative_to(nominal, m2=1.5)`` is a true arm
        whose m2 is 1.5 times the controller's. (:meth:`scaled` multiplies this
        plant's own values instead.)"""
        if not isinstance(model, TwoLinkArm):
            raise TypeError(f"model must be a TwoLinkArm, got {type(model).__name__}")
        from .._validate import finite_float

        names = [f.name for f in fields(TwoLinkParams)]
        bad = sorted(set(factors) - set(names))
        if bad:
            raise ValueError(f"unknown parameter(s) {bad}; allowed: {', '.join(names)}")
        f = {k: finite_float(f"factor of {k}", v, positive=True) for k, v in factors.items()}
        return TwoLinkArm(replace(self.params, **{k: getattr(model.params, k) * v for k, v in f.items()}))

    # --- the engine's plant family ---------------------------------------------
    def kernel_spec(self):
        return PLANT_TWOLINK, self.params.as_array()

    # --- the three pieces -------------------------------------------------
    def _mcg(self, q, dq):
        q = self._state("q", q)
        dq = self._state("dq", dq)
        return mcg(PLANT_TWOLINK, self.params.as_array(), q, dq, 2)

    def mass_matrix(self, q) -> np.ndarray:
        return self._mcg(q, np.zeros(2))[0]

    def coriolis(self, q, dq) -> np.ndarray:
        return self._mcg(q, dq)[1]

    def gravity(self, q) -> np.ndarray:
        return self._mcg(q, np.zeros(2))[2]

    def coriolis_printed(self, q, dq) -> np.ndarray:
        """The matrix Z printed in (25); ``Z dq == C dq`` but Z is not Christoffel."""
        q = self._state("q", q)
        dq = self._state("dq", dq)
        p = self.params
        h = -p.m2 * p.l1 * p.l2 * math.sin(q[1])
        return np.array([[2 * h * dq[1], h * dq[1]], [-h * dq[0], 0.0]])
