"""The one reduced-dynamics solver of bounds against scipy.integrate.quad.

On the surface, a single joint (or two joints with equal gains started at
equal errors, which stay equal) obeys a scalar ODE dy/dt = -rate(y), so the
time to go from y0 down to a level is the integral of dy / rate(y), which
quad evaluates independently of the Dormand-Prince solver."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from fixedtime import bounds as B
from fixedtime.controllers import FTNSMGains

HI, R = 9 / 7, 11 / 13
A1, A2 = 1.6, 0.7
TOLS = (0.1, 1e-3, 1e-6)


def rate(y, surface, scale, switch_at):
    """|dy/dt| at y > 0 written out from (12)-(14) with the Section 4 chi;
    ``scale``: ||z1|| / y (1 for one joint, sqrt(2) for two equal joints);
    ``switch_at``: the y where Theta switches from 1 to Theta1/Theta2."""
    th = HI if (surface == "huang_jia" or y > switch_at) else 1.0
    chi = 1.0 + 2.0 * 5.0 * math.atan(2.0 * (scale * y) ** 3) / math.pi if surface == "ftnsm" else 1.0
    return chi * (A1 * y ** th + A2 * y ** R)


def quad_time(y0, y_end, surface, scale=1.0, switch_at=1.0):
    """integral_{y_end}^{y0} dy / rate(y), in u = ln y, split where Theta switches."""
    if y_end >= y0:
        return 0.0
    lo, hi = math.log(y_end), math.log(y0)
    pts = [math.log(switch_at)] if lo < math.log(switch_at) < hi else None
    val, err = quad(lambda u: math.exp(u) / rate(math.exp(u), surface, scale, switch_at), lo, hi, points=pts,
                    limit=400, epsabs=1e-13, epsrel=1e-12)
    assert err < 1e-9
    return val


def quad_time_zero(y0, surface, scale=1.0, switch_at=1.0):
    """Time to y = 0 in P = y^(1-r): dt = dP / ((1-r) chi (a1 y^(Theta-r) + a2)), no singularity."""
    P0 = y0 ** (1 - R)

    def f(P):
        y = P ** (1 / (1 - R))
        return y ** R / ((1 - R) * rate(y, surface, scale, switch_at)) if y > 0 else 1 / ((1 - R) * A2)

    ps = switch_at ** (1 - R)
    val, _ = quad(f, 0.0, P0, points=[ps] if ps < P0 else None, limit=400, epsabs=1e-13, epsrel=1e-12)
    return val


@pytest.mark.parametrize("surface", ["ftnsm", "huang_jia", "ni"])
def test_one_joint_times_equal_quadrature(surface):
    g = FTNSMGains(a1=A1, a2=A2)
    y0 = np.array([2e-4, 0.05, 0.999, 1.0, 3.0, 80.0, 1e4])
    for norm in B.NORMS:     # one joint: both reductions are |z1|
        T, T0 = B.reduced_times(np.concatenate([y0, -y0])[:, None], g, TOLS, surface, norm=norm)
        for b, y in enumerate(np.concatenate([y0, y0])):
            for k, tol in enumerate(TOLS):
                assert T[b, k] == pytest.approx(quad_time(y, tol, surface), abs=1e-6)
            assert T0[b] == pytest.approx(quad_time_zero(y, surface), abs=1e-6)
    # the single-start function is the same solver
    assert B.reduced_dynamics_time([-3.0], g, 1e-6, surface=surface) == pytest.approx(
        quad_time(3.0, 1e-6, surface), abs=1e-6)


@pytest.mark.parametrize("theta_switch", ["norm", "element"])
def test_two_norms_on_two_equal_joints_equal_quadrature(theta_switch):
    # equal gains, equal starts: z1 = (y, y) for all t, ||z1||_2 = sqrt(2) y, max |z1_i| = y
    g = FTNSMGains(a1=(A1, A1), a2=(A2, A2))
    s2 = math.sqrt(2.0)
    switch_at = 1 / s2 if theta_switch == "norm" else 1.0
    y0 = np.array([0.01, 0.6, 0.9, 5.0, 300.0])
    Z0 = np.column_stack([y0, -y0])
    T2, T02 = B.reduced_times(Z0, g, TOLS, "ftnsm", theta_switch, norm="2")
    Tm, T0m = B.reduced_times(Z0, g, TOLS, "ftnsm", theta_switch, norm="max")
    for b, y in enumerate(y0):
        for k, tol in enumerate(TOLS):
            assert T2[b, k] == pytest.approx(quad_time(y, tol / s2, "ftnsm", s2, switch_at), abs=1e-6)
            assert Tm[b, k] == pytest.approx(quad_time(y, tol, "ftnsm", s2, switch_at), abs=1e-6)
        want0 = quad_time_zero(y, "ftnsm", s2, switch_at)
        assert T02[b] == pytest.approx(want0, abs=1e-6) and T0m[b] == pytest.approx(want0, abs=1e-6)
    # the 2-norm test is the stricter one: strictly later wherever the start is outside the level
    # (about 0.17 s at 1e-3 rad, the time y takes from 1e-3 to 1e-3/sqrt(2))
    outside = s2 * y0[:, None] > np.array(TOLS)[None, :]
    assert (T2[outside] > Tm[outside] + 1e-3).all()
    assert T2[-1, 1] - Tm[-1, 1] == pytest.approx(quad_time(1e-3, 1e-3 / s2, "ftnsm", s2, switch_at), abs=1e-6)
    single = B.reduced_dynamics_time(Z0[-1], g, 1e-3, norm="max", theta_switch=theta_switch)
    assert single == pytest.approx(Tm[-1, 1], abs=1e-12)


def test_norms_agree_when_one_joint_starts_at_zero():
    # the second joint stays at 0, so ||z1||_2 = max |z1_i| = |z1_1|
    T2, _ = B.reduced_times([[5.0, 0.0], [0.0, -0.3]], None, TOLS, norm="2")
    Tm, _ = B.reduced_times([[5.0, 0.0], [0.0, -0.3]], None, TOLS, norm="max")
    assert np.array_equal(T2, Tm)


def test_each_criterion_is_per_joint_and_max_norm_is_the_slowest_joint():
    # Ni et al.'s variable: no chi, Theta per element, so the joints decouple
    z0 = [50.0, 0.4]
    each = B.reduced_dynamics_time(z0, None, 1e-5, surface="ni", criterion="each")
    assert each.shape == (2,)
    assert B.reduced_dynamics_time(z0, None, 1e-5, surface="ni", norm="max") == pytest.approx(each.max(), abs=1e-12)
    # joint 2 reaches z1 = 0 exactly (finite time) before joint 1 reaches 1e-5: the norms then agree
    _, T0 = B.reduced_times([[0.0, 0.4]], None, (1e-5,), "ni", norm="max")
    assert T0[0] < each[0]
    assert B.reduced_dynamics_time(z0, None, 1e-5, surface="ni", norm="2") == pytest.approx(each.max(), abs=1e-9)


def test_reduced_times_shapes_limits_and_errors():
    T, T0 = B.reduced_times(np.ones((3, 2)), None, (0.1, 0.01), norm="max")
    assert T.shape == (3, 2) and T0.shape == (3,) and (T[:, 0] < T[:, 1]).all() and (T[:, 1] < T0).all()
    T, T0 = B.reduced_times([[1e-3, 1e-3]], None, (0.1,), norm="2")      # already inside
    assert T[0, 0] == 0.0 and T0[0] > 0
    T, T0 = B.reduced_times([[10.0, 10.0]], None, (1e-6,), norm="2", t_max=0.5)
    assert math.isinf(T[0, 0]) and math.isinf(T0[0])
    with pytest.raises(TypeError, match="norm"):
        B.reduced_times([[1.0, 1.0]])                                     # the reduction must be named
    with pytest.raises(ValueError, match="norm must be"):
        B.reduced_times([[1.0, 1.0]], norm="1")
    with pytest.raises(ValueError, match="tolerances"):
        B.reduced_times([[1.0, 1.0]], tolerances=(0.1, -1.0), norm="max")
    with pytest.raises(ValueError, match="z0"):
        B.reduced_times([[1.0, np.nan]], norm="max")
    with pytest.raises(ValueError, match="surface"):
        B.reduced_times([[1.0, 1.0]], surface="x", norm="max")
    with pytest.raises(ValueError, match="rtol"):
        B.reduced_times([[1.0, 1.0]], norm="max", rtol=0.0)
    with pytest.raises(ValueError, match="z0"):
        B.reduced_dynamics_time([[1.0, 1.0]])
    with pytest.raises(ValueError, match="criterion"):
        B.reduced_dynamics_time([1.0, 1.0], criterion="sum")
