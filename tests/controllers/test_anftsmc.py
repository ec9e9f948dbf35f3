"""Tests of the ANFTSMC baseline (paper eqs. 28-30; the sign_convention / epsilon readings of docs/paper-notes.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fixedtime as ft
from fixedtime import ANFTSMC, ANFTSMCGains, PaperDisturbance, PaperReference, TwoLinkArm

TRUE = TwoLinkArm.paper_true()
NOMINAL = TwoLinkArm.paper_nominal()
REF = PaperReference()
G = ANFTSMCGains()


def sig(x, a):
    return np.sign(x) * np.abs(x) ** a


def sigma_28(z1, z2, g=G):
    """(28) per joint: z1 + alpha1 sig^alpha(z1) + alpha2 sig^beta(z2)."""
    return z1 + g.alpha1 * sig(z1, g.alpha) + g.alpha2 * sig(z2, g.beta)


def test_paper_parameters():
    assert (G.alpha, G.beta, G.xi, G.alpha1, G.alpha2, G.k) == (2.0, 5 / 3, 0.5, 1.0, 1.0, 50.0)
    assert (G.lambda0, G.lambda1, G.lambda2, G.epsilon) == (0.01, 0.01, 0.01, 0.01)
    c = ANFTSMC(model=NOMINAL)
    assert c.sign_convention == "standard" and c.n_state == 6
    np.testing.assert_array_equal(c.initial_state(), np.zeros(6))


def test_sigma_matches_eq28_and_kernel():
    c = ANFTSMC(model=NOMINAL)
    rng = np.random.default_rng(11)
    for _ in range(50):
        z1, z2 = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)
        np.testing.assert_allclose(c.sliding_variable(z1, z2, np.zeros(2), np.zeros(2)), sigma_28(z1, z2),
                                   rtol=1e-14, atol=1e-15)
    res = ft.simulate(TRUE, c, REF, q0=[0.5, 0.2], t_final=1.0, dt=1e-3, disturbance=PaperDisturbance())
    for k in range(0, res.t.size, 89):
        s = sigma_28(res.error[k], res.dq[k] - res.dq_ref[k])
        assert res.sigma_norm[k] == pytest.approx(np.linalg.norm(s), rel=1e-12, abs=1e-15)


def test_sigma_dot_matches_finite_differences():
    c = ANFTSMC(model=NOMINAL)
    dt = 1e-3
    res = ft.simulate(TRUE, c, REF, q0=[1.2, -0.6], t_final=3.0, dt=dt)
    assert res.ok
    N = res.t.size
    _, _, ddqd = REF.evaluate(res.t)
    s = np.array([c.sliding_variable(res.q[k], res.dq[k], res.q_ref[k], res.dq_ref[k]) for k in range(N)])
    ds = np.array([c.sliding_derivative(res.q[k], res.dq[k], TRUE.forward_dynamics(res.q[k], res.dq[k], res.tau[k]),
                                        res.q_ref[k], res.dq_ref[k], ddqd[k]) for k in range(N)])
    fd = (-s[4:] + 8 * s[3:-1] - 8 * s[1:-3] + s[:-4]) / (12 * dt)
    an = ds[2:-2]
    err = np.abs(fd - an).max(axis=1) / np.maximum(1.0, np.abs(an).max(axis=1))
    # away from zero crossings of z1, z2 (fractional powers) and of sigma (tanh(sigma/eps) is steep)
    z2 = res.dq - res.dq_ref
    bad = np.zeros(N, dtype=bool)
    for f in (res.error[:, 0], res.error[:, 1], z2[:, 0], z2[:, 1], s[:, 0], s[:, 1]):
        for k in np.nonzero(np.diff(np.sign(f)))[0]:
            bad[max(0, k - 5):k + 7] = True
    keep = ~bad[2:-2]
    assert keep.sum() > 2500
    assert np.abs(s[0]).max() > 0.5 and np.abs(s[-1]).max() < 0.01  # reaching phase and layer both sampled
    assert np.median(err[keep]) < 1e-8
    assert err[keep].max() < 1e-3


def test_sigma_dot_is_reaching_law_plus_D():
    """standard convention: sigma_dot = alpha2 beta |z2|^(beta-1) (-k sigma - rho tanh(sigma/eps) + D),
    D = M^-1 (tau + d - b) - M0^-1 (tau - b0), rho_i = b0_i + b1_i |q_i| + b2_i dq_i^2 + xi."""
    c = ANFTSMC(model=NOMINAL)
    dist = PaperDisturbance()
    res = ft.simulate(TRUE, c, REF, q0=[0.5, 0.2], t_final=2.0, dt=1e-3, disturbance=dist)
    assert res.ok
    _, _, ddqd = REF.evaluate(res.t)
    d = dist.evaluate(res.t)
    for k in range(0, res.t.size, 13):
        q, dq, tau, x = res.q[k], res.dq[k], res.tau[k], res.controller_state[k]
        z1 = q - res.q_ref[k]
        z2 = dq - res.dq_ref[k]
        ddq = TRUE.forward_dynamics(q, dq, tau + d[k])
        sdot = c.sliding_derivative(q, dq, ddq, res.q_ref[k], res.dq_ref[k], ddqd[k])
        s = sigma_28(z1, z2)
        rho = x[0:2] + x[2:4] * np.abs(q) + x[4:6] * dq**2 + G.xi
        D = ddq - NOMINAL.forward_dynamics(q, dq, tau)
        want = G.alpha2 * G.beta * np.abs(z2) ** (G.beta - 1) * (-G.k * s - rho * np.tanh(s / G.epsilon) + D)
        np.testing.assert_allclose(sdot, want, rtol=1e-8, atol=1e-9 * max(1.0, np.abs(want).max()))
        # adaptation (30), per joint
        _, dx = c.output(res.t[k], q, dq, (res.q_ref[k], res.dq_ref[k], ddqd[k]), x)
        w = np.abs(s) * np.abs(z2) ** (G.beta - 1)
        np.testing.assert_allclose(dx, np.concatenate([0.01 * w, 0.01 * w * np.abs(q), 0.01 * w * dq**2]),
                                   rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("conv", ["printed", "outside"])
def test_other_conventions_torque(conv):
    """tau_printed = tau_eq + (k sigma + rho tanh), tau_outside = tau_eq - (...), tau_standard =
    tau_eq - M0 (...): the three differ only in the robust term."""
    rng = np.random.default_rng(5)
    std = ANFTSMC(model=NOMINAL)
    other = ANFTSMC(model=NOMINAL, sign_convention=conv)
    for _ in range(20):
        q, dq = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        r = (rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2))
        x = rng.uniform(0, 1, 6)
        t_std, _ = std.output(0.0, q, dq, r, x)
        t_oth, _ = other.output(0.0, q, dq, r, x)
        s = sigma_28(q - r[0], dq - r[1])
        robust = G.k * s + (x[0:2] + x[2:4] * np.abs(q) + x[4:6] * dq**2 + G.xi) * np.tanh(s / G.epsilon)
        t_eq = t_std + NOMINAL.mass_matrix(q) @ robust
        want = t_eq + robust if conv == "printed" else t_eq - robust
        np.testing.assert_allclose(t_oth, want, rtol=1e-10, atol=1e-10)


def test_standard_and_outside_bounded_printed_diverges():
    kw = dict(q0=[0.5, 0.2], t_final=30.0, dt=1e-3, disturbance=PaperDisturbance())
    for conv, emax in (("standard", 0.02), ("outside", 0.3)):  # outside: k sigma in N m is weak
        res = ft.simulate(TRUE, ANFTSMC(model=NOMINAL, sign_convention=conv), REF, **kw)
        assert res.ok, (conv, res.message)
        assert np.abs(res.error[res.t >= 5]).max() < emax
        assert np.isfinite(res.controller_state).all() and (res.controller_state >= 0).all()
    res = ft.simulate(TRUE, ANFTSMC(model=NOMINAL, sign_convention="printed"), REF, **kw)
    assert res.status in ("diverged", "non-finite") and res.t_stop < 1.0


def test_epsilon_changes_the_result():
    kw = dict(q0=[0.5, 0.2], t_final=3.0, dt=1e-3, disturbance=PaperDisturbance())
    a = ft.simulate(TRUE, ANFTSMC(model=NOMINAL), REF, **kw)
    b = ft.simulate(TRUE, ANFTSMC(model=NOMINAL, gains=ANFTSMCGains(epsilon=0.1)), REF, **kw)
    assert a.ok and b.ok and np.abs(a.q - b.q).max() > 1e-5


def test_perfect_model_no_disturbance_converges():
    res = ft.simulate(TRUE, ANFTSMC(model=TRUE), REF, q0=[0.5, 0.2], t_final=10.0, dt=1e-3)
    assert res.ok
    assert np.abs(res.error[res.t >= 8]).max() < 1e-4


@pytest.mark.parametrize("z1,z2", [((0.0, 0.0), (0.0, 0.0)), ((0.0, 0.0), (0.3, -0.2)), ((0.1, -0.2), (0.0, 0.0)),
                                   ((1e-300, 0.0), (-1e-300, 5e-324))],
                         ids=["on reference", "z1=0", "z2=0", "tiny"])
@pytest.mark.parametrize("conv", ["standard", "printed", "outside"])
def test_finite_at_singular_points(z1, z2, conv):
    c = ANFTSMC(model=NOMINAL, sign_convention=conv)
    zero = np.zeros(2)
    for x in (np.zeros(6), np.full(6, 0.3)):
        tau, dx = c.output(0.0, np.array(z1), np.array(z2), (zero, zero, np.array([0.1, -0.2])), x)
        assert np.isfinite(tau).all() and np.isfinite(dx).all()
    assert np.isfinite(c.sliding_derivative(z1, z2, [0.1, 0.1], zero, zero, zero)).all()
    # sigma = 0 with z != 0: z1 = -alpha2 sig^beta(z2) / ... choose z2 so that sigma_1 = 0
    z1b = np.array([0.1, 0.0])
    z2b = -np.sign(z1b + sig(z1b, 2.0)) * np.abs(z1b + sig(z1b, 2.0)) ** (1 / G.beta)
    assert np.abs(sigma_28(z1b, z2b)).max() < 1e-15
    tau, dx = c.output(0.0, z1b, z2b, (zero, zero, zero), np.zeros(6))
    assert np.isfinite(tau).all() and np.isfinite(dx).all()


def test_start_on_reference_stays_on_it():
    qd, dqd, ddqd = REF(0.0)
    res = ft.simulate(TRUE, ANFTSMC(model=TRUE), REF, q0=qd, dq0=dqd, t_final=1.0, dt=1e-3)
    assert res.ok and np.isfinite(res.tau).all()
    np.testing.assert_allclose(res.tau[0], TRUE.inverse_dynamics(qd, dqd, ddqd), rtol=1e-13, atol=1e-13)
    # the equivalent term |z2|^(2-beta) and the surface's sig^(1/beta) are not Lipschitz at 0,
    # so the discrete loop drifts off the reference by a discretisation error (~2e-7 rad in 1 s
    # at 1 ms) that shrinks with the step
    fine = ft.simulate(TRUE, ANFTSMC(model=TRUE), REF, q0=qd, dq0=dqd, t_final=1.0, dt=1e-4)
    coarse_err = np.abs(res.error).max()
    assert coarse_err < 1e-6
    assert np.abs(fine.error).max() < coarse_err / 5


@pytest.mark.parametrize("kw,pattern", [
    (dict(beta=1.0), r"beta must satisfy 1 < beta < 2, got 1\.0"),
    (dict(beta=2.0), r"beta must satisfy 1 < beta < 2"),
    (dict(alpha=1.5), r"alpha must be greater than beta, got alpha=1\.5"),
    (dict(alpha=0.0), r"alpha must be > 0"),
    (dict(epsilon=0.0), r"epsilon must be > 0"),
    (dict(epsilon=math.nan), r"epsilon must be finite"),
    (dict(k=0.0), r"k must be positive and finite"),
    (dict(k=(50.0, -1.0)), r"k must be positive and finite \(a scalar or one value per joint\)"),
    (dict(xi=math.inf), r"xi must be positive and finite"),
    (dict(alpha1=-1.0), r"alpha1 must be positive and finite"),
    (dict(alpha2=0.0), r"alpha2 must be positive and finite"),
    (dict(lambda0=0.0), r"lambda0 must be positive and finite"),
    (dict(lambda1=-0.01), r"lambda1 must be positive and finite"),
    (dict(lambda2=math.nan), r"lambda2 must be positive and finite"),
])
def test_gains_validation(kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        ANFTSMCGains(**kw)


def test_controller_validation():
    with pytest.raises(ValueError, match=r"ANFTSMC option sign_convention must be one of 'standard', 'printed', "
                                         r"'outside'; got 'inside'"):
        ANFTSMC(model=NOMINAL, sign_convention="inside")
    with pytest.raises(ValueError, match=r"ANFTSMC gain k must have length 2"):
        ANFTSMC(model=NOMINAL, gains=ANFTSMCGains(k=(1.0, 2.0, 3.0)))
    with pytest.raises(TypeError, match=r"gains must be ANFTSMCGains"):
        ANFTSMC(model=NOMINAL, gains=None)
    c = ANFTSMC(model=NOMINAL, gains=ANFTSMCGains(k=(40.0, 60.0)))
    assert c.gains.k == (40.0, 60.0)
