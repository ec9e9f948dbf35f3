"""Bounds: (15), Remark 2, Lemma 1 typed in here from the paper; reduced
sliding dynamics against an independent quadrature of the same scalar ODE."""

import math

import numpy as np
import pytest

from fixedtime import bounds as B
from fixedtime.controllers import FTNSMGains

PAPER = FTNSMGains()


def eq15(a1, a2, T1, T2, T3, T4):
    return T4 / (a1 * (T4 - T3)) * math.log(1 + a1 / a2) + T2 / (a1 * (T1 - T2))


def test_theorem1_bound_paper_gains():
    per, overall = B.theorem1_bound(PAPER, 2)
    j1 = 13 / (1.6 * 2) * math.log(1 + 1.6 / 0.7) + 7 / (1.6 * 2)
    j2 = 13 / (1.7 * 2) * math.log(1 + 1.7 / 1.3) + 7 / (1.7 * 2)
    assert per == pytest.approx([j1, j2], rel=1e-12)
    assert overall == pytest.approx(max(j1, j2)) and overall == pytest.approx(7.0202, abs=1e-4)


def test_theorem1_bound_other_gains_and_n():
    g = FTNSMGains(Theta1=11, Theta2=5, Theta3=3, Theta4=7, a1=(2.0, 0.5, 1.0), a2=(0.5, 3.0, 1.0))
    per, overall = B.theorem1_bound(g, 3)
    want = [eq15(a, b, 11, 5, 3, 7) for a, b in ((2.0, 0.5), (0.5, 3.0), (1.0, 1.0))]
    assert per == pytest.approx(want, rel=1e-12)
    assert overall == pytest.approx(max(want))


def test_remark2_Ta_Tb():
    ta = max(13 / (0.7 * 2) + 7 / (1.6 * 2), 13 / (1.3 * 2) + 7 / (1.7 * 2))
    assert B.remark2_Ta(PAPER) == pytest.approx(ta)
    tbp = max(13 / (0.7 * 2) * math.log(1 + 1.6 / 0.7) + 7 / 3.2, 13 / (1.3 * 2) * math.log(1 + 1.7 / 1.3) + 7 / 3.4)
    assert B.remark2_Tb(PAPER, variant="printed") == pytest.approx(tbp)
    # derived the way (15) is, T_b coincides with (15)
    assert B.remark2_Tb(PAPER, variant="derived") == pytest.approx(B.theorem1_bound(PAPER)[1])
    assert B.remark2_Tb(PAPER, per_joint=True).shape == (2,)
    with pytest.raises(ValueError, match="variant"):
        B.remark2_Tb(PAPER, variant="other")


def test_lemma1_bound_and_residual_set():
    assert B.lemma1_time_bound(2.0, 3.0, 0.5, 2.0) == pytest.approx(1 / (2 * 0.5) + 1 / (3 * 1.0))
    # the exact settling time of dV/dt = -a V^q1 - b V^q2 from any V0 is below the bound
    a, b, q1, q2 = 2.0, 3.0, 0.5, 2.0
    for V0 in (0.01, 1.0, 1e3, 1e8):
        u = np.linspace(math.log(1e-300), math.log(V0), 200001)
        V = np.exp(u)
        T = np.trapezoid(V / (a * V ** q1 + b * V ** q2), u)
        assert T < B.lemma1_time_bound(a, b, q1, q2)
    want = min((0.3 / (0.5 * 2.0)) ** (1 / 0.5), (0.3 / (0.5 * 3.0)) ** (1 / 2.0))
    assert B.lemma1_residual_set(2.0, 3.0, 0.5, 2.0, 0.3, 0.5) == pytest.approx(want)
    with pytest.raises(ValueError, match="q1"):
        B.lemma1_time_bound(1.0, 1.0, 1.0, 2.0)
    with pytest.raises(ValueError, match="q2"):
        B.lemma1_time_bound(1.0, 1.0, 0.5, 1.0)
    with pytest.raises(ValueError, match="nu_theta"):
        B.lemma1_residual_set(1.0, 1.0, 0.5, 2.0, 0.1, 1.0)
    with pytest.raises(ValueError, match="alpha1"):
        B.lemma1_time_bound(-1.0, 1.0, 0.5, 2.0)


# ---- the reduced dynamics -----------------------------------------------------------------
def scalar_rate(z, a1, a2, surface, g=PAPER):
    """|dz/dt| of the scalar reduced dynamics at z > 0, written out from (12)-(14)."""
    hi, r = g.Theta1 / g.Theta2, g.Theta3 / g.Theta4
    th = hi if (surface == "huang_jia" or z > 1.0) else 1.0
    chi = 1 + 2 * g.Lambda_a * math.atan(g.Lambda_b * z ** g.Lambda_c) / math.pi if surface == "ftnsm" else 1.0
    return chi * (a1 * z ** th + a2 * z ** r)


def quadrature_time(z0, tol, a1, a2, surface):
    """t = integral_tol^z0 dz / rate(z), with z = exp(u), Gauss-Legendre per panel,
    split at z = 1 where Theta switches."""
    x, w = np.polynomial.legendre.leggauss(40)
    edges = [math.log(tol), math.log(z0)]
    if tol < 1.0 < z0:
        edges.insert(1, 0.0)
    total = 0.0
    for lo, hi in zip(edges[:-1], edges[1:]):
        panels = np.linspace(lo, hi, 200)
        for a, b in zip(panels[:-1], panels[1:]):
            u = 0.5 * (b - a) * x + 0.5 * (a + b)
            z = np.exp(u)
            total += 0.5 * (b - a) * sum(wi * zi / scalar_rate(zi, a1, a2, surface) for wi, zi in zip(w, z))
    return total


@pytest.mark.parametrize("surface", ["ftnsm", "huang_jia", "ni"])
@pytest.mark.parametrize("z0", [0.1, 3.0, 1e4])
def test_scalar_reduced_dynamics_time_matches_quadrature(surface, z0):
    g = FTNSMGains(a1=1.6, a2=0.7)
    got = B.reduced_dynamics_time([z0], g, 1e-6, surface=surface)
    want = quadrature_time(z0, 1e-6, 1.6, 0.7, surface)
    assert got == pytest.approx(want, rel=1e-6)
    assert B.reduced_dynamics_time([-z0], g, 1e-6, surface=surface) == pytest.approx(got, rel=1e-9)


def test_decoupled_vector_case_matches_per_joint_quadrature():
    # Ni et al.'s variable has no chi and switches Theta per element: the joints decouple
    times = B.reduced_dynamics_time([50.0, 0.4], PAPER, 1e-5, surface="ni", criterion="each")
    assert times[0] == pytest.approx(quadrature_time(50.0, 1e-5, 1.6, 0.7, "ni"), rel=1e-6)
    assert times[1] == pytest.approx(quadrature_time(0.4, 1e-5, 1.7, 1.3, "ni"), rel=1e-6)
    # the norm criterion is met when the slower joint is (almost) done
    tn = B.reduced_dynamics_time([50.0, 0.4], PAPER, 1e-5, surface="ni")
    assert tn <= max(times) + 1e-9


def test_reduced_dynamics_rhs_by_hand():
    z = np.array([0.6, -0.9])          # ||z|| > 1: Theta = 9/7 under the norm switch
    nrm = math.hypot(0.6, 0.9)
    chi = 1 + 2 * 5 * math.atan(2 * nrm ** 3) / math.pi
    sig = lambda x, a: math.copysign(abs(x) ** a, x)  # noqa: E731
    want = [-chi * (1.6 * sig(0.6, 9 / 7) + 0.7 * sig(0.6, 11 / 13)),
            -chi * (1.7 * sig(-0.9, 9 / 7) + 1.3 * sig(-0.9, 11 / 13))]
    assert B.reduced_dynamics_rhs(z, PAPER) == pytest.approx(want, rel=1e-13)
    el = B.reduced_dynamics_rhs(z, PAPER, theta_switch="element")    # |z_i| < 1: linear term
    assert el[0] == pytest.approx(-chi * (1.6 * 0.6 + 0.7 * 0.6 ** (11 / 13)), rel=1e-13)
    assert B.reduced_dynamics_rhs([0.0, 0.0], PAPER).tolist() == [0.0, 0.0]
    with pytest.raises(ValueError, match="surface"):
        B.reduced_dynamics_rhs(z, PAPER, surface="other")


def test_theorem1_holds_numerically_from_far_away():
    rows = B.theorem1_check(PAPER, starts=[0.1, 1e4], tol=1e-6, surfaces=("ftnsm",))
    assert all(r["within"] and 0 < r["time"] < r["bound"] for r in rows)
    # fixed time: from 1e4 rad it is barely slower than from 10 rad
    assert rows[1]["time"] < 1.5 * B.reduced_dynamics_time([10.0, 10.0], PAPER, 1e-6)


# ---- the T = T_bar + T_sigma reconstruction ------------------------------------------------
def hand_T(l):
    """(47)-(52) and Lemma 1 (4) evaluated by hand with the Section 4 gains
    (alpha3 = 0.9, alpha4 = 0.6, phi1/phi2 = 9/7, varphi = 0.7, ell = 1.4,
    d = 1.5, n = 2): alpha3 pairs with sig^phi, exponent (1 + 9/7)/2 = 8/7 > 1,
    with the printed Pi1 (the Lemma 3 form); alpha4 with sig^varphi, exponent
    (1 + 0.7)/2 = 0.85 < 1, with the printed Pi2 (Lemma 2, no 3 or n factor)."""
    varpi = 1.4 * 1.5 * (2 * l - 1) / (2 * l)
    pi1 = 3 ** ((1 - 9 / 7) / 2) * min(2 ** ((1 + 9 / 7) / 2) * 2 ** ((1 - 9 / 7) / 2) * 0.9, varpi ** (8 / 7))
    pi2 = min(2 ** 0.85 * 0.6, varpi ** 0.85)
    t_bar = 1 / (pi2 * (1 - 0.85)) + 1 / (pi1 * (8 / 7 - 1))
    t_sigma = max(13 / (1.6 * 2) * math.log(1 + 1.6 / 0.7) + 7 / (1.6 * 2),
                  13 / (1.7 * 2) * math.log(1 + 1.7 / 1.3) + 7 / (1.7 * 2))
    return pi1, pi2, t_bar, t_bar + t_sigma


def test_settling_time_estimate_equals_hand_evaluation():
    scan = B.settling_time_estimate(PAPER, 2)
    assert (scan["q1"], scan["q2"]) == (pytest.approx(0.85), pytest.approx(8 / 7))
    for row in scan["rows"]:
        pi1, pi2, t_bar, t = hand_T(row["l"])
        assert (row["Pi1"], row["Pi2"], row["T_bar"], row["T"]) == (
            pytest.approx(pi1, rel=1e-12), pytest.approx(pi2, rel=1e-12), pytest.approx(t_bar, rel=1e-12),
            pytest.approx(t, rel=1e-12))
    # the numbers the documentation quotes
    assert hand_T(1.0)[3] == pytest.approx(21.16, abs=5e-3)
    assert scan["T_max"] == pytest.approx(hand_T(0.6)[3], rel=1e-12)
    # l -> infinity: varpi -> 2.1, Pi1 -> 3^(-1/7) 1.8, Pi2 -> 2^0.85 0.6
    lim = 1 / (2 ** 0.85 * 0.6 * 0.15) + 7 / (3 ** (-1 / 7) * 1.8) + hand_T(1.0)[3] - hand_T(1.0)[2]
    assert scan["T_limit"] == pytest.approx(lim, rel=1e-12) and scan["T_min"] == pytest.approx(lim, rel=1e-12)
    assert scan["T_limit"] == pytest.approx(17.734, abs=1e-3)
    # the l that gives the paper's 21 s, found by a bisection on the hand formula
    lo, hi = 0.6, 1000.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if hand_T(mid)[3] > 21.0 else (lo, mid)
    assert scan["l_for_paper_T"] == pytest.approx(lo, rel=1e-9) and lo == pytest.approx(1.0116, abs=1e-4)
    assert B.settling_time_estimate(PAPER, 2, l=lo)["rows"][0]["T"] == pytest.approx(21.0, rel=1e-9)
    assert scan["assumptions"]
    for bad in (0.5, float("inf"), "1", True):
        with pytest.raises(ValueError, match="l must"):
            B.settling_time_estimate(PAPER, 2, l=bad)



@pytest.mark.parametrize("kw,exc,words", [
    (dict(directions=[1.0, 2.0]), ValueError, ["directions must be a sequence of error directions", "(2,)"]),
    (dict(directions=[[0.0, 0.0]]), ValueError, ["non-zero"]),
    (dict(directions=[[1.0, np.nan]]), ValueError, ["finite"]),
    (dict(starts=[-1.0]), ValueError, ["starts must be positive"]),
    (dict(starts=[]), ValueError, ["starts must be positive"]),
    (dict(starts="x"), TypeError, ["starts must be numbers"]),
])
def test_theorem1_check_rejects_bad_starts_and_directions(kw, exc, words):
    """A flat direction (1, 2) used to be read as two 0-d directions and raise IndexError."""
    with pytest.raises(exc) as e:
        B.theorem1_check(**kw)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
