"""The tree's Coriolis matrix against Pinocchio's computeCoriolisMatrix, the
RNEA Coriolis part and the skew-symmetry of dM/dt - 2C (dM/dt by central
finite differences of the compiled CRBA along dq)."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime.plants.tree import TreeDynamics  # noqa: E402

from test_tree import _max_rel, _robot  # noqa: E402


@pytest.mark.parametrize("spec", ["panda", "ur5", "branched"])
def test_coriolis_matrix_equals_pinocchio(spec, tmp_path_factory):
    robot = _robot(spec, tmp_path_factory)
    model = robot.model
    data = model.createData()
    T = TreeDynamics(robot.tree_params())
    n = robot.n_dof
    rng = np.random.default_rng(5)
    worst_pin = worst_cdq = worst_skew = 0.0
    for k in range(1000):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        C = T.coriolis_matrix(q, dq)
        Cp = pin.computeCoriolisMatrix(model, data, q, dq)
        worst_pin = max(worst_pin, _max_rel(C, Cp))
        G = T.gravity(q)
        worst_cdq = max(worst_cdq, _max_rel(C @ dq, T.bias(q, dq) - G))
        if k < 50:
            h = 1e-6
            Md = (T.mass_matrix(q + h * dq) - T.mass_matrix(q - h * dq)) / (2 * h)
            N = Md - 2 * C
            worst_skew = max(worst_skew, float(np.abs(N + N.T).max()) / max(1.0, float(np.abs(Md).max())))
    assert worst_pin < 1e-12, worst_pin
    assert worst_cdq < 1e-12, worst_cdq
    assert worst_skew < 1e-6, worst_skew  # finite-difference accuracy


def test_coriolis_matrix_of_the_paper_arm_is_the_closed_form(tmp_path_factory):
    from fixedtime import TwoLinkArm, TwoLinkParams
    from test_tree import _two_link_robot

    p = TwoLinkParams()
    arm = TwoLinkArm(p)
    T = TreeDynamics(_two_link_robot(tmp_path_factory, p).tree_params())
    rng = np.random.default_rng(2)
    for _ in range(100):
        q = rng.uniform(-3, 3, 2)
        dq = rng.uniform(-3, 3, 2)
        # the Christoffel matrix is unique given M: the closed form's C (paper eq. 25)
        np.testing.assert_allclose(T.coriolis_matrix(q, dq), arm.coriolis(q, dq), rtol=0, atol=1e-12)
