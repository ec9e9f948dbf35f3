"""A compiled plant seen only through its Python methods, so that ``simulate`` runs it
through the Python-object loop (fixedtime._pyloop): the tests compare that loop with the
compiled one on the same plant."""

from __future__ import annotations

from fixedtime.plants.base import PlantBase


class NoKernel(PlantBase):
    """``plant`` without its ``kernel_spec``: mass matrix, Coriolis matrix and gravity only."""

    def __init__(self, plant):
        self.p = plant
        self.n_dof = plant.n_dof

    def mass_matrix(self, q):
        return self.p.mass_matrix(q)

    def coriolis(self, q, dq):
        return self.p.coriolis(q, dq)

    def gravity(self, q):
        return self.p.gravity(q)
