"""The engine's plant families against independent dynamics, 1,000 random states each.

* two-link arm: the closed form of the paper's eq. (25) (Christoffel C, and the printed
  Z with Z dq = C dq);
* planar n-link arm (n = 3, 5): NumPy from the point-mass Lagrangian, M = sum_i m_i
  J_i^T J_i + diag(J_rotor), C from finite differences of M (Christoffel symbols),
  G from finite differences of the potential energy;
* kinematic trees: Pinocchio (crba, rnea, computeCoriolisMatrix, aba) on URDF robots
  of example-robot-data.

Tolerances: closed forms agree to rounding (1e-12 of the largest entry); quantities
from finite differences (5-point stencil, step 1e-3: truncation ~1e-12 of the scale,
round-off ~1e-13 / 1e-3) to 1e-8 of the scale; Pinocchio (another algorithm) to 1e-10.
"""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime import TwoLinkArm
from fixedtime.plants.nlink import NLinkPlanarArm

N_STATES = 1000


def states(n, count, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (count, n)), rng.uniform(-3.0, 3.0, (count, n)),
            rng.uniform(-20.0, 20.0, (count, n)))


def engine_accel(plant, q, dq, tau):
    """The engine's own acceleration of the plant family (fixedtime._engine.plant_accel),
    or None where the extension does not export it."""
    from fixedtime import _engine

    if not hasattr(_engine, "plant_accel"):
        return None
    code, p = plant.kernel_spec()
    n = plant.n_dof
    acc = np.empty(n)
    ws = np.zeros(max(int(_engine.plant_work_size(code, n)), 1))
    ok = _engine.plant_accel(code, np.ascontiguousarray(p, float), q, dq, tau, np.zeros(n), acc, ws)
    assert ok
    return acc


# ---------------------------------------------------------------------------------------
# two-link arm, eq. (25)
# ---------------------------------------------------------------------------------------
def twolink_closed_form(p, q, dq):
    m1, m2, l1, l2, J1, J2, g = p.m1, p.m2, p.l1, p.l2, p.J1, p.J2, p.g
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[(m1 + m2) * l1 ** 2 + m2 * l2 ** 2 + 2 * m2 * l1 * l2 * c2 + J1, m2 * l2 ** 2 + m2 * l1 * l2 * c2],
                  [m2 * l2 ** 2 + m2 * l1 * l2 * c2, m2 * l2 ** 2 + J2]])
    h = -m2 * l1 * l2 * s2
    C = np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])
    Z = np.array([[2 * h * dq[1], h * dq[1]], [-h * dq[0], 0.0]])  # as printed in (25)
    G = np.array([(m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * np.cos(q[0] + q[1]),
                  m2 * g * l2 * np.cos(q[0] + q[1])])
    return M, C, Z, G


@pytest.mark.parametrize("arm", [TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()], ids=["true", "nominal"])
def test_two_link_closed_form(arm):
    Q, DQ, TAU = states(2, N_STATES, 1)
    for q, dq, tau in zip(Q, DQ, TAU):
        M, C, Z, G = twolink_closed_form(arm.params, q, dq)
        sM, sC, sG = np.abs(M).max(), np.abs(C).max() + 1e-300, np.abs(G).max()
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=1e-12 * sM)
        np.testing.assert_allclose(arm.coriolis(q, dq), C, rtol=0, atol=1e-12 * sC)
        np.testing.assert_allclose(arm.coriolis_printed(q, dq) @ dq, Z @ dq, rtol=0, atol=1e-12 * sC * 3)
        np.testing.assert_allclose(arm.gravity(q), G, rtol=0, atol=1e-12 * sG)
        b = C @ dq + G
        np.testing.assert_allclose(arm.bias(q, dq), b, rtol=0, atol=1e-12 * (sC * 3 * 3 + sG))
        acc = np.linalg.solve(M, tau - b)
        scale = np.abs(np.linalg.solve(M, np.abs(tau) + np.abs(b))).max() * np.linalg.cond(M)
        np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau), acc, rtol=0, atol=1e-13 * scale)
        got = engine_accel(arm, q, dq, tau)
        if got is not None:
            np.testing.assert_allclose(got, acc, rtol=0, atol=1e-13 * scale)


def test_two_link_is_the_two_joint_nlink_arm():
    # the docstring's promise: NLinkPlanarArm at n = 2 is the paper's arm (same bits not
    # required, the same numbers to rounding)
    p = TwoLinkArm.paper_true().params
    nl = NLinkPlanarArm((p.m1, p.m2), (p.l1, p.l2), (p.J1, p.J2), p.g)
    Q, DQ, _ = states(2, 200, 2)
    for q, dq in zip(Q, DQ):
        M, C, _, G = twolink_closed_form(p, q, dq)
        np.testing.assert_allclose(nl.mass_matrix(q), M, rtol=0, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(nl.coriolis(q, dq) @ dq, C @ dq, rtol=0, atol=1e-11 * (1 + np.abs(C).max()))
        np.testing.assert_allclose(nl.gravity(q), G, rtol=0, atol=1e-12 * np.abs(G).max())


# ---------------------------------------------------------------------------------------
# planar n-link arm from the point-mass Lagrangian
# ---------------------------------------------------------------------------------------
def nlink_positions(q, lengths):
    """(..., n, 2) positions of the point masses at the link ends; angles from the
    horizontal, each joint relative to the previous link."""
    th = np.cumsum(q, axis=-1)
    return np.stack([np.cumsum(lengths * np.cos(th), axis=-1), np.cumsum(lengths * np.sin(th), axis=-1)], axis=-1)


def nlink_jacobians(q, lengths):
    """(..., n, 2, n): d p_i / d q_j = sum_{k=j..i} l_k (-sin th_k, cos th_k) for j <= i."""
    n = q.shape[-1]
    th = np.cumsum(q, axis=-1)
    dx = -lengths * np.sin(th)
    dy = lengths * np.cos(th)
    J = np.zeros(q.shape[:-1] + (n, 2, n))
    for i in range(n):
        for j in range(i + 1):
            J[..., i, 0, j] = dx[..., j:i + 1].sum(axis=-1)
            J[..., i, 1, j] = dy[..., j:i + 1].sum(axis=-1)
    return J


def nlink_M(q, m, lengths, J_rot):
    J = nlink_jacobians(q, lengths)
    M = np.einsum("i,...iak,...ial->...kl", m, J, J)
    return M + np.diag(J_rot)


def nlink_V(q, m, lengths, g):
    return np.einsum("i,...i->...", m * g, nlink_positions(q, lengths)[..., 1])


def fd5(f, q, h=1e-3):
    """d f / d q_k for every k by the 5-point stencil; f maps (..., n) -> (..., *S);
    returns (..., n, *S)."""
    n = q.shape[-1]
    out = []
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        out.append((-f(q + 2 * e) + 8 * f(q + e) - 8 * f(q - e) + f(q - 2 * e)) / (12 * h))
    return np.stack(out, axis=q.ndim - 1)


NLINK_ARMS = {
    3: NLinkPlanarArm((1.2, 0.8, 0.5), (0.6, 0.5, 0.35), (0.05, 0.02, 0.01), 9.81),
    5: NLinkPlanarArm((1.0, 0.9, 0.7, 0.4, 0.3), (0.5, 0.45, 0.4, 0.3, 0.2), (0.0, 0.1, 0.0, 0.03, 0.02), 9.81),
}


@pytest.mark.parametrize("n", sorted(NLINK_ARMS))
def test_nlink_against_lagrangian(n):
    arm = NLINK_ARMS[n]
    m, ln, Jr, g = (np.array(arm.masses), np.array(arm.lengths), np.array(arm.inertias), arm.g)
    Q, DQ, TAU = states(n, N_STATES, 10 + n)
    M = nlink_M(Q, m, ln, Jr)                                   # (N, n, n)
    dM = fd5(lambda x: nlink_M(x, m, ln, Jr), Q)                # (N, i, k, j): dM_kj / dq_i
    G = fd5(lambda x: nlink_V(x, m, ln, g), Q)                  # (N, n)
    # Christoffel: C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) dq_i
    gam = 0.5 * (dM + np.transpose(dM, (0, 3, 2, 1)) - np.transpose(dM, (0, 2, 1, 3)))
    # gam[N, i, k, j] = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k)
    C = np.einsum("nikj,ni->nkj", gam, DQ)
    sM = np.abs(M).max()
    for k in range(N_STATES):
        q, dq, tau = Q[k], DQ[k], TAU[k]
        sC = np.abs(dM[k]).max() * np.abs(dq).max() * n
        sG = m.sum() * g * ln.sum()
        np.testing.assert_allclose(arm.mass_matrix(q), M[k], rtol=0, atol=1e-12 * sM)
        np.testing.assert_allclose(arm.coriolis(q, dq), C[k], rtol=0, atol=1e-8 * sC)
        np.testing.assert_allclose(arm.gravity(q), G[k], rtol=0, atol=1e-8 * sG)
        b = C[k] @ dq + G[k]
        np.testing.assert_allclose(arm.bias(q, dq), b, rtol=0, atol=1e-8 * (sC * np.abs(dq).max() * n + sG))
        # the Christoffel matrix makes dM/dt - 2C skew-symmetric (a property, not a reference)
        Mdot = np.einsum("ikj,i->kj", dM[k], dq)
        S = Mdot - 2 * arm.coriolis(q, dq)
        np.testing.assert_allclose(S + S.T, 0.0, atol=1e-8 * sC)
        acc = np.linalg.solve(M[k], tau - b)
        scale = np.linalg.cond(M[k]) * np.abs(np.linalg.solve(M[k], np.abs(tau) + np.abs(b))).max()
        np.testing.assert_allclose(arm.forward_dynamics(q, dq, tau), acc, rtol=0, atol=1e-8 * scale)
        got = engine_accel(arm, q, dq, tau)
        if got is not None:
            np.testing.assert_allclose(got, acc, rtol=0, atol=1e-8 * scale)


# ---------------------------------------------------------------------------------------
# kinematic trees against Pinocchio
# ---------------------------------------------------------------------------------------
pin = pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

ROBOTS = ("ur5", "panda", "xarm7", "z1")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    from fixedtime.plants import PinocchioRobot

    try:
        return PinocchioRobot(request.param)
    except ImportError as exc:
        pytest.skip(str(exc))


def test_tree_against_pinocchio(robot):
    from fixedtime.plants.tree import TreeDynamics

    tree = TreeDynamics(robot.tree_params())
    model = robot.model
    data = model.createData()
    n = robot.n_dof
    assert tree.n_dof == n
    lo, hi = robot.position_limits
    lo = np.maximum(lo, -np.pi)
    hi = np.minimum(hi, np.pi)
    rng = np.random.default_rng(3)
    Q = rng.uniform(lo, hi, (N_STATES, n))
    DQ = rng.uniform(-2.0, 2.0, (N_STATES, n))
    TAU = rng.uniform(-1.0, 1.0, (N_STATES, n)) * np.minimum(robot.effort_limits, 100.0)
    worst = dict(M=0.0, b=0.0, G=0.0, C=0.0, acc=0.0)
    for k in range(N_STATES):
        q, dq, tau = Q[k], DQ[k], TAU[k]
        qc = robot.configuration(q)
        M = pin.crba(model, data, qc).copy()
        M = np.triu(M) + np.triu(M, 1).T
        b = pin.rnea(model, data, qc, dq, np.zeros(n)).copy()
        G = pin.rnea(model, data, qc, np.zeros(n), np.zeros(n)).copy()
        C = pin.computeCoriolisMatrix(model, data, qc, dq).copy()
        acc = pin.aba(model, data, qc, dq, tau).copy()
        sM = np.abs(M).max()
        sb = np.abs(b).max() + np.abs(G).max() + sM
        gM, gb, gG, gC = tree.mass_matrix(q), tree.bias(q, dq), tree.gravity(q), tree.coriolis_matrix(q, dq)
        gacc = tree.forward_dynamics(q, dq, tau)
        sacc = np.linalg.cond(M) * np.abs(np.linalg.solve(M, np.abs(tau) + np.abs(b))).max()
        for name, got, want, s in (("M", gM, M, sM), ("b", gb, b, sb), ("G", gG, G, sb),
                                   ("C", gC, C, np.abs(C).max() + sM), ("acc", gacc, acc, sacc)):
            err = float(np.abs(got - want).max() / s)
            worst[name] = max(worst[name], err)
            assert err <= 1e-10, (robot, name, k, err)
