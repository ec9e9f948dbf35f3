"""Property and closed-form tests of the Euler-Lagrange plants.

Every plant must satisfy the plant contracts (docs/testing.md; M symmetric
positive definite, C(q, 0) = 0, dM/dt - 2C skew-symmetric, forward dynamics
inverts inverse dynamics). The two-link arm is also compared with the paper's
eq. (25) typed out again here, and the n-link arm with an independent model
built from the mass positions (Jacobians by finite differences) and from the
Lagrangian (Coriolis term by finite differences).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fixedtime.plants import NLinkPlanarArm, TwoLinkArm, TwoLinkParams

RNG_SEED = 20261212
N_STATES = 60


def random_states(n, count=N_STATES, seed=RNG_SEED):
    rng = np.random.default_rng(seed + n)
    for _ in range(count):
        q = rng.uniform(-math.pi, math.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        ddq = rng.uniform(-5.0, 5.0, n)
        yield q, dq, ddq


# ---------------------------------------------------------------------------
# Eq. (25) typed out independently of the library
# ---------------------------------------------------------------------------
def paper_M(p, q):
    m1, m2, l1, l2, J1, J2 = p["m1"], p["m2"], p["l1"], p["l2"], p["J1"], p["J2"]
    c2 = math.cos(q[1])
    m11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2 + J1
    m12 = m2 * l2**2 + m2 * l1 * l2 * c2
    m22 = m2 * l2**2 + J2
    return np.array([[m11, m12], [m12, m22]])


def paper_Z(p, q, dq):
    """The matrix printed in (25) (not the Christoffel one)."""
    s2 = math.sin(q[1])
    k = p["m2"] * p["l1"] * p["l2"] * s2
    return np.array([[-2 * k * dq[1], -k * dq[1]], [k * dq[0], 0.0]])


def paper_G(p, q):
    m1, m2, l1, l2, g = p["m1"], p["m2"], p["l1"], p["l2"], p["g"]
    return np.array([(m1 + m2) * g * l1 * math.cos(q[0]) + m2 * g * l2 * math.cos(q[0] + q[1]),
                     m2 * g * l2 * math.cos(q[0] + q[1])])


TRUE = dict(m1=0.6, m2=1.8, l1=1.0, l2=0.8, J1=6.0, J2=6.0, g=9.81)   # Section 4
NOMINAL = dict(m1=0.5, m2=1.5, l1=1.0, l2=0.8, J1=5.0, J2=5.0, g=9.81)

TWO_LINK = [pytest.param(TwoLinkArm.paper_true(), TRUE, id="paper_true"),
            pytest.param(TwoLinkArm.paper_nominal(), NOMINAL, id="paper_nominal")]


def nlink_of(p):
    return NLinkPlanarArm((p["m1"], p["m2"]), (p["l1"], p["l2"]), (p["J1"], p["J2"]), p["g"])


ALL_PLANTS = [
    pytest.param(TwoLinkArm.paper_true(), id="twolink_true"),
    pytest.param(TwoLinkArm.paper_nominal(), id="twolink_nominal"),
    pytest.param(nlink_of(TRUE), id="nlink2"),
    pytest.param(NLinkPlanarArm((0.7, 1.1, 0.4), (0.9, 0.6, 0.5), (0.2, 0.0, 0.05), 9.81), id="nlink3"),
    pytest.param(NLinkPlanarArm((1.2, 0.9, 0.8, 0.6, 0.5, 0.3), (0.5, 0.45, 0.4, 0.35, 0.3, 0.2),
                                (0.1, 0.1, 0.05, 0.05, 0.02, 0.0), 9.81), id="nlink6"),
]


def test_paper_parameters():
    assert TwoLinkArm.paper_true().params == TwoLinkParams(**TRUE)
    assert TwoLinkArm.paper_nominal().params == TwoLinkParams(**NOMINAL)


@pytest.mark.parametrize("arm,p", TWO_LINK)
def test_two_link_matches_eq25(arm, p):
    for q, dq, _ in random_states(2):
        M = arm.mass_matrix(q)
        np.testing.assert_allclose(M, paper_M(p, q), rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(arm.gravity(q), paper_G(p, q), rtol=1e-14, atol=1e-13)
        Cdq = arm.coriolis(q, dq) @ dq
        Zdq = paper_Z(p, q, dq) @ dq
        np.testing.assert_allclose(Cdq, Zdq, rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(arm.coriolis_printed(q, dq), paper_Z(p, q, dq), rtol=1e-14, atol=1e-13)
        np.testing.assert_allclose(arm.bias(q, dq), Zdq + paper_G(p, q), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("arm,p", TWO_LINK)
def test_two_link_christoffel_form(arm, p):
    """docs/paper-notes.md: C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]], h = -m2 l1 l2 sin q2,
    which differs from the printed Z as a matrix."""
    q = np.array([0.3, 1.1])
    dq = np.array([0.7, -1.3])
    h = -p["m2"] * p["l1"] * p["l2"] * math.sin(q[1])
    C = np.array([[h * dq[1], h * (dq[0] + dq[1])], [-h * dq[0], 0.0]])
    np.testing.assert_allclose(arm.coriolis(q, dq), C, rtol=1e-14, atol=1e-14)
    assert not np.allclose(arm.coriolis(q, dq), arm.coriolis_printed(q, dq))


@pytest.mark.parametrize("arm,p", TWO_LINK)
def test_printed_Z_is_not_skew_compatible(arm, p):
    """dM/dt - 2Z is not skew-symmetric (why the library exposes the Christoffel C)."""
    q = np.array([0.3, 1.1])
    dq = np.array([0.7, -1.3])
    s2 = math.sin(q[1])
    dM = -p["m2"] * p["l1"] * p["l2"] * s2 * dq[1] * np.array([[2.0, 1.0], [1.0, 0.0]])
    N = dM - 2 * arm.coriolis_printed(q, dq)
    assert np.abs(N + N.T).max() > 1e-3


def central_dM_dt(plant, q, dq, eps=1e-6):
    """dM/dt along the motion = (M(q + eps dq) - M(q - eps dq)) / (2 eps)."""
    return (plant.mass_matrix(q + eps * dq) - plant.mass_matrix(q - eps * dq)) / (2 * eps)


@pytest.mark.parametrize("plant", ALL_PLANTS)
def test_mass_matrix_symmetric_positive_definite(plant):
    n = plant.n_dof
    for q, _, _ in random_states(n):
        M = plant.mass_matrix(q)
        assert M.shape == (n, n)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("plant", ALL_PLANTS)
def test_coriolis_vanishes_at_rest(plant):
    n = plant.n_dof
    for q, _, _ in random_states(n):
        assert np.array_equal(plant.coriolis(q, np.zeros(n)), np.zeros((n, n)))


@pytest.mark.parametrize("plant", ALL_PLANTS)
def test_dMdt_minus_2C_is_skew_symmetric(plant):
    n = plant.n_dof
    for q, dq, _ in random_states(n):
        N = central_dM_dt(plant, q, dq) - 2.0 * plant.coriolis(q, dq)
        scale = max(1.0, np.abs(plant.coriolis(q, dq)).max())
        assert np.abs(N + N.T).max() < 1e-7 * scale


@pytest.mark.parametrize("plant", ALL_PLANTS)
def test_coriolis_linear_in_dq(plant):
    n = plant.n_dof
    for q, dq, ddq in random_states(n, count=10):
        C = plant.coriolis(q, 2.0 * dq - 0.5 * ddq)
        np.testing.assert_allclose(C, 2.0 * plant.coriolis(q, dq) - 0.5 * plant.coriolis(q, ddq),
                                   rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("plant", ALL_PLANTS)
def test_forward_inverts_inverse_dynamics(plant):
    n = plant.n_dof
    for q, dq, ddq in random_states(n):
        tau = plant.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(tau, plant.mass_matrix(q) @ ddq + plant.coriolis(q, dq) @ dq
                                   + plant.gravity(q), rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(plant.forward_dynamics(q, dq, tau), ddq, rtol=1e-10, atol=1e-10)


# ---------------------------------------------------------------------------
# n-link arm: against the two-link arm and against a model built in the test
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("p", [TRUE, NOMINAL, dict(m1=1.3, m2=0.4, l1=0.7, l2=1.2, J1=0.0, J2=0.3, g=3.7)])
def test_nlink_with_two_links_is_the_two_link_arm(p):
    two = TwoLinkArm(TwoLinkParams(**p))
    nl = nlink_of(p)
    assert nl.n_dof == 2
    for q, dq, ddq in random_states(2):
        np.testing.assert_allclose(nl.mass_matrix(q), two.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(nl.coriolis(q, dq), two.coriolis(q, dq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(nl.gravity(q), two.gravity(q), rtol=0, atol=1e-12)
        tau = two.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(nl.forward_dynamics(q, dq, tau), two.forward_dynamics(q, dq, tau),
                                   rtol=0, atol=1e-12)


def mass_positions(arm, q):
    """(n, 2) positions of the point masses: p_k = sum_{j<=k} l_j (cos th_j, sin th_j)."""
    th = np.cumsum(q)
    L = np.asarray(arm.lengths)
    return np.cumsum(np.stack([L * np.cos(th), L * np.sin(th)], axis=1), axis=0)


def independent_M_G(arm, q, eps=1e-6):
    """M = sum_k m_k J_k^T J_k + diag(J_rotor), G = dV/dq, both by finite differences
    of the mass positions (no formula shared with the library)."""
    n = arm.n_dof
    m = np.asarray(arm.masses)
    Jac = np.zeros((n, 2, n))
    for c in range(n):
        e = np.zeros(n)
        e[c] = eps
        Jac[:, :, c] = (mass_positions(arm, q + e) - mass_positions(arm, q - e)) / (2 * eps)
    M = np.einsum("k,kxa,kxb->ab", m, Jac, Jac) + np.diag(arm.inertias)
    G = arm.g * np.einsum("k,ka->a", m, Jac[:, 1, :])
    return M, G


@pytest.mark.parametrize("plant", [p for p in ALL_PLANTS if p.id.startswith("nlink")])
def test_nlink_matches_model_from_positions(plant):
    for q, _, _ in random_states(plant.n_dof, count=15):
        M, G = independent_M_G(plant, q)
        np.testing.assert_allclose(plant.mass_matrix(q), M, rtol=0, atol=1e-8)
        np.testing.assert_allclose(plant.gravity(q), G, rtol=0, atol=1e-8)


@pytest.mark.parametrize("plant", [p for p in ALL_PLANTS if p.id.startswith("nlink")])
def test_nlink_coriolis_from_lagrangian(plant):
    """C(q, dq) dq = dM/dt dq - (1/2) d/dq (dq^T M(q) dq), by central differences."""
    n = plant.n_dof
    eps = 1e-6
    for q, dq, _ in random_states(n, count=15):
        grad = np.empty(n)
        for c in range(n):
            e = np.zeros(n)
            e[c] = eps
            grad[c] = (dq @ plant.mass_matrix(q + e) @ dq - dq @ plant.mass_matrix(q - e) @ dq) / (2 * eps)
        expected = central_dM_dt(plant, q, dq) @ dq - 0.5 * grad
        np.testing.assert_allclose(plant.coriolis(q, dq) @ dq, expected, rtol=0, atol=1e-7)


def test_nlink_uniform_and_scaled():
    arm = NLinkPlanarArm.uniform(4, mass=2.0, length=0.3, inertia=0.1)
    assert arm.n_dof == 4 and arm.masses == (2.0,) * 4 and arm.inertias == (0.1,) * 4
    big = arm.scaled(mass=1.5, inertia=2.0)
    assert big.masses == (3.0,) * 4 and big.inertias == (0.2,) * 4 and big.lengths == arm.lengths
    q = np.array([0.1, -0.4, 0.9, 0.3])
    # doubling every mass and rotor inertia doubles M and G
    two = arm.scaled(mass=2.0, inertia=2.0)
    np.testing.assert_allclose(two.mass_matrix(q), 2 * arm.mass_matrix(q), rtol=1e-14)
    np.testing.assert_allclose(two.gravity(q), 2 * arm.gravity(q), rtol=1e-14)


def test_two_link_scaled():
    arm = TwoLinkArm.paper_nominal().scaled(m2=1.2, J1=1.2)
    assert arm.params.m2 == pytest.approx(1.8) and arm.params.J1 == pytest.approx(6.0)
    assert arm.params.m1 == 0.5
    with pytest.raises(ValueError, match=r"unknown TwoLinkParams field\(s\) \['mass_scale'\]"):
        TwoLinkArm.paper_nominal().scaled(mass_scale=2.0)  # (mass= scales both link masses)


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("field,value,pattern", [
    ("m1", 0.0, r"TwoLinkParams\.m1 must be > 0"),
    ("m2", -1.0, r"TwoLinkParams\.m2 must be > 0"),
    ("l1", 0.0, r"TwoLinkParams\.l1 must be > 0"),
    ("l2", -0.8, r"TwoLinkParams\.l2 must be > 0"),
    ("J1", -1e-3, r"TwoLinkParams\.J1 must be >= 0"),
    ("J2", -6.0, r"TwoLinkParams\.J2 must be >= 0"),
    ("m1", math.nan, r"TwoLinkParams\.m1 must be finite"),
    ("l2", math.inf, r"TwoLinkParams\.l2 must be finite"),
    ("J1", -math.inf, r"TwoLinkParams\.J1 must be finite"),
    ("g", math.nan, r"TwoLinkParams\.g must be finite"),
])
def test_two_link_params_validation(field, value, pattern):
    with pytest.raises(ValueError, match=pattern):
        TwoLinkParams(**{field: value})


def test_two_link_params_type_and_zero_inertia():
    with pytest.raises(TypeError, match=r"TwoLinkParams\.m1 must be a real number"):
        TwoLinkParams(m1="0.6")
    with pytest.raises(TypeError, match=r"TwoLinkParams\.J2 must be a real number"):
        TwoLinkParams(J2=True)
    with pytest.raises(TypeError, match="params must be a TwoLinkParams"):
        TwoLinkArm(params={"m1": 1.0})
    arm = TwoLinkArm(TwoLinkParams(J1=0.0, J2=0.0))  # zero rotor inertia is allowed
    assert np.linalg.eigvalsh(arm.mass_matrix([0.2, 0.4])).min() > 0


@pytest.mark.parametrize("kwargs,pattern", [
    (dict(masses=(1.0, 0.0), lengths=(1.0, 1.0)), r"masses must be > 0 for every joint"),
    (dict(masses=(1.0, -2.0, 1.0), lengths=(1.0, 1.0, 1.0)), r"masses must be > 0 for every joint"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 0.0)), r"lengths must be > 0 for every joint"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0), inertias=(0.1, -0.1)), r"inertias must be >= 0 for every joint"),
    (dict(masses=(1.0, math.nan), lengths=(1.0, 1.0)), r"masses must be finite"),
    (dict(masses=(1.0, 1.0), lengths=(math.inf, 1.0)), r"lengths must be finite"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0, 1.0)), r"lengths must have length 2"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0), inertias=(0.1, 0.1, 0.1)), r"inertias must have length 2"),
    (dict(masses=(1.0, 1.0), lengths=(1.0, 1.0), g=math.nan), r"g must be finite"),
    (dict(masses=(), lengths=()), r"masses must list at least one link"),
])
def test_nlink_validation(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        NLinkPlanarArm(**kwargs)


@pytest.mark.parametrize("plant", [ALL_PLANTS[0], ALL_PLANTS[3]])
def test_state_shape_is_checked(plant):
    n = plant.n_dof
    with pytest.raises(ValueError, match=rf"q must have shape \({n},\)"):
        plant.mass_matrix(np.zeros(n + 1))
    with pytest.raises(ValueError, match=rf"dq must have shape \({n},\)"):
        plant.coriolis(np.zeros(n), np.zeros(n - 1))
    with pytest.raises(ValueError, match=rf"tau must have shape \({n},\)"):
        plant.forward_dynamics(np.zeros(n), np.zeros(n), np.zeros((n, 1)))
