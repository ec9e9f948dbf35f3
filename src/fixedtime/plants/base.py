"""The Euler-Lagrange plant protocol.

A plant describes ``M(q) ddq + C(q, dq) dq + G(q) = tau + d``. It exposes the
three pieces ``mass_matrix``, ``coriolis`` (the Christoffel matrix) and
``gravity``; :class:`PlantBase` derives ``bias``, ``inverse_dynamics`` and
``forward_dynamics`` from them, so a closed-form arm, an n-link arm and a URDF
robot are interchangeable.

Plants that can run inside the compiled closed loop also provide
``kernel_spec()`` returning ``(plant_code, parameter_array)``; see
:mod:`fixedtime.plants._compiled`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """What the simulator and the controllers need from a robot model."""

    @property
    def n_dof(self) -> int: ...

    def mass_matrix(self, q) -> np.ndarray: ...

    def coriolis(self, q, dq) -> np.ndarray: ...

    def gravity(self, q) -> np.ndarray: ...

    def bias(self, q, dq) -> np.ndarray: ...

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray: ...

    def forward_dynamics(self, q, dq, tau) -> np.ndarray: ...


class PlantBase:
    """Derived quantities shared by every plant. Subclasses define ``n_dof``,
    ``mass_matrix``, ``coriolis`` and ``gravity``."""

    n_dof: int

    def _state(self, name, value) -> np.ndarray:
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (self.n_dof,):
            raise ValueError(f"{name} must have shape ({self.n_dof},), got {arr.shape}")
        if not np.isfinite(arr).all():
            raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        return arr

    def bias(self, q, dq) -> np.ndarray:
        """``C(q, dq) dq + G(q)``: everything but the inertial term."""
        dq = self._state("dq", dq)
        return self.coriolis(q, dq) @ dq + self.gravity(q)

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        """Torque ``M(q) ddq + C(q, dq) dq + G(q)`` that produces ``ddq``."""
        ddq = self._state("ddq", ddq)
        return self.mass_matrix(q) @ ddq + self.bias(q, dq)

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """Acceleration ``M(q)^-1 (tau - C dq - G)`` under the torque ``tau``."""
        tau = self._state("tau", tau)
        return np.linalg.solve(self.mass_matrix(q), tau - self.bias(q, dq))
