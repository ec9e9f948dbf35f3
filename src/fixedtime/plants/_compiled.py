"""The plant families of the C engine, by code.

A compiled plant is ``(code, params)``: an integer and a float64 parameter row
whose layout the family's C file documents (and the Python class that produces
it builds). The code picks the family's entry in the engine's registry
(``src/fixedtime/c/ft_registry.c``); one entry serves every parameter value of
its family.

Codes:
    0  two-link planar arm (:class:`~fixedtime.plants.TwoLinkArm`, ``ft_twolink.c``)
    1  n-link planar arm with point masses (:class:`~fixedtime.plants.NLinkPlanarArm`,
       ``ft_nlink.c``)
    2  fixed-base kinematic tree of revolute/prismatic joints
       (:class:`~fixedtime.plants.pinocchio.PinocchioRobot`, ``ft_tree.c``), which
       yields M and the bias C dq + G directly instead of the C matrix
    3  the tree of code 2 run against a controller model that is the same tree
       with every inertial parameter scaled by one factor k, its parameters the
       plant's followed by k: the plant takes M and C dq + G from the model's
       evaluation at the same state (M0 / k, b0 / k) instead of evaluating the
       tree a second time. No plant reports this code: ``simulate`` and
       ``simulate_batch`` choose it (:func:`fixedtime.plants.tree.share_tree_model`),
       and the model keeps code 2's parameters.
"""

from __future__ import annotations

from .._extension import engine as _engine

PLANT_TWOLINK = 0
PLANT_NLINK = 1
PLANT_TREE = 2
PLANT_TREE_SHARED = 3


def mcg(code, params, q, dq, n):
    """M(q), C(q, dq), G(q) of a two-link (code 0) or n-link (code 1) arm, from the engine."""
    import numpy as np

    M = np.empty((n, n))
    C = np.empty((n, n))
    G = np.empty(n)
    _engine.mcg(code, np.ascontiguousarray(params, dtype=np.float64), np.ascontiguousarray(q, dtype=np.float64),
                np.ascontiguousarray(dq, dtype=np.float64), M, C, G)
    return M, C, G
