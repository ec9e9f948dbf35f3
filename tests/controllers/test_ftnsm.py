"""Tests of the adaptive FTNSM controller (paper eqs. 12-24, the options of docs/paper-notes.md).

References used here, all independent of the library's law:
* ``ftnsm_reference``: the equations transcribed again in NumPy;
* finite differences of the sliding variable along simulated trajectories;
* the true and nominal plant models (the lumped term D);
* exact values at the branch points of (13) and (23).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import ftnsm_reference as ref
import fixedtime as ft
from fixedtime import AdaptiveFTNSM, FTNSMGains, PaperDisturbance, PaperReference, TwoLinkArm
from fixedtime.controllers.ftnsm import switch_exponent

TRUE = TwoLinkArm.paper_true()
NOMINAL = TwoLinkArm.paper_nominal()
REF = PaperReference()
G0 = FTNSMGains()
A1 = np.array([1.6, 1.7])
A2 = np.array([0.7, 1.3])
DELTA = np.array([0.01, 0.01])

OPTION_VALUES = dict(AdaptiveFTNSM.OPTIONS)
#: every single option value (docs/paper-notes.md), one at a time on top of the defaults
SINGLE_OPTIONS = [{}] + [{k: v} for k, vals in OPTION_VALUES.items() for v in vals[1:]] + [{"h0": (0.5, 0.1)}]


def ctrl(**kw):
    return AdaptiveFTNSM(model=NOMINAL, **kw)


def opt_id(o):
    return ",".join(f"{k}={v}" for k, v in o.items()) or "defaults"


# ---------------------------------------------------------------------------
# the sliding variable against the transcription
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("surface", ["ftnsm", "huang_jia", "ni"])
@pytest.mark.parametrize("theta_switch", ["norm", "element"])
@pytest.mark.parametrize("j_coeff", ["derived", "printed"])
def test_sigma_matches_transcription(surface, theta_switch, j_coeff):
    c = ctrl(surface=surface, theta_switch=theta_switch, j_coeff=j_coeff)
    rng = np.random.default_rng(7)
    for k in range(80):
        scale = [0.005, 0.05, 0.5, 2.0][k % 4]  # inside Delta, both sides of ||z1|| = 1
        z1 = rng.uniform(-scale, scale, 2)
        z2 = rng.uniform(-1.0, 1.0, 2)
        qd = rng.uniform(-1, 1, 2)
        dqd = rng.uniform(-1, 1, 2)
        got = c.sliding_variable(qd + z1, dqd + z2, qd, dqd)
        want = ref.sigma(z1, z2, G0, A1, A2, DELTA, j_coeff=j_coeff, theta_switch=theta_switch,
                         surface=surface)
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)


def test_compiled_sigma_norm_is_the_sliding_variable():
    c = ctrl()
    res = ft.simulate(TRUE, c, REF, q0=[0.5, 0.2], t_final=1.0, dt=1e-3, disturbance=PaperDisturbance())
    for k in range(0, res.t.size, 97):
        s = c.sliding_variable(res.q[k], res.dq[k], res.q_ref[k], res.dq_ref[k])
        assert res.sigma_norm[k] == pytest.approx(np.linalg.norm(s), rel=1e-13, abs=1e-15)


# ---------------------------------------------------------------------------
# sigma_d (13) at |z1_i| = Delta
# ---------------------------------------------------------------------------
def sigma_d_through_api(c, z1):
    """sigma_d recovered from the public sliding variable at z2 = 0 and ||z1|| < 1
    (Theta = 1 there): sigma_i = chi (a1_i z1_i + a2_i sigma_d_i)."""
    z1 = np.asarray(z1, dtype=float)
    s = c.sliding_variable(z1, np.zeros(2), np.zeros(2), np.zeros(2))
    return (s / ref.chi(z1, G0) - A1 * z1) / A2


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_sigma_d_continuous_with_derived_j(sign):
    c = ctrl(j_coeff="derived")
    D = 0.01
    r = G0.Theta3 / G0.Theta4
    h = 1e-7
    f = lambda x: sigma_d_through_api(c, [sign * x, 0.0])[0]  # noqa: E731
    # value: both branches meet at Delta^r
    assert f(D) == pytest.approx(sign * D**r, rel=1e-12)
    assert f(D * (1 - 1e-12)) == pytest.approx(sign * D**r, rel=1e-9)
    # slope from the left (quadratic branch) and from the right (power branch), one-sided differences
    left = (f(D - h) - f(D - 2 * h)) / h
    right = (f(D + 2 * h) - f(D + h)) / h
    exact = sign * r * D ** (r - 1)
    assert left == pytest.approx(exact, rel=1e-4)
    assert right == pytest.approx(exact, rel=1e-4)
    # the analytic sigma_d_dot (17) is continuous too: sigma_dot at z2 = (1, 0), ddq = ddq_d
    sdot = lambda x: c.sliding_derivative([sign * x, 0.0], [1.0, 0.0], [0.0, 0.0], np.zeros(2), np.zeros(2),  # noqa: E731
                                          np.zeros(2))[0]
    assert sdot(D - 1e-12) == pytest.approx(sdot(D), rel=1e-8)


def test_sigma_d_jumps_with_printed_j():
    c = ctrl(j_coeff="printed")
    D = 0.01
    r = G0.Theta3 / G0.Theta4
    inside = sigma_d_through_api(c, [D * (1 - 1e-12), 0.0])[0]
    outside = sigma_d_through_api(c, [D, 0.0])[0]
    assert outside == pytest.approx(D**r, rel=1e-12)
    # literal j1 = (2 T4 - T3/T4) D^(r-1), j2 = (T3 - T4/T4) D^(r-2): j1 D + j2 D^2 = (2 T4 - r + T3 - 1) D^r
    assert inside == pytest.approx((2 * 13 - r + 11 - 1) * D**r, rel=1e-9)
    assert inside - outside > 30 * D**r  # a jump of ~35 times the value
    # and the printed slopes do not match either
    h = 1e-7
    f = lambda x: sigma_d_through_api(c, [x, 0.0])[0]  # noqa: E731
    left = (f(D - h) - f(D - 2 * h)) / h
    right = (f(D + 2 * h) - f(D + h)) / h
    assert abs(left - right) > 10 * abs(right)


def test_j_coefficients_helper():
    j1, j2 = ctrl().j_coefficients()
    w1, w2 = ref.j_coeffs(G0, DELTA, "derived")
    np.testing.assert_allclose(j1, w1, rtol=1e-15)
    np.testing.assert_allclose(j2, w2, rtol=1e-15)
    j1, j2 = ctrl(j_coeff="printed").j_coefficients()
    w1, w2 = ref.j_coeffs(G0, DELTA, "printed")
    np.testing.assert_allclose(j1, w1, rtol=1e-15)
    np.testing.assert_allclose(j2, w2, rtol=1e-15)


def _prepared(c):
    """The engine's prepared FTNSM parameters of controller ``c`` (ft_ftnsm_params, then
    a1, a2, Delta, j1, j2 of n each)."""
    from fixedtime.controllers.base import law_info

    code, g, o = c.kernel_spec()
    P = np.zeros(law_info(code, c.n_dof).params_size)
    assert ft._engine.law_prepare(code, g, o, P) == c.n_dof
    return P


@pytest.mark.parametrize("reading", ["derived", "printed"])
def test_the_prepared_parameters_carry_the_j_constants_of_the_reading(reading):
    """The law reads j1, j2 of (13) from its prepared parameters (computed once per run,
    not two pows per joint per stage): they are the transcription's values for the
    reading, per joint, after the gains row's own a1, a2, Delta."""
    c = AdaptiveFTNSM(model=TwoLinkArm.paper_nominal(), gains=FTNSMGains(Delta=(0.01, 0.03)), j_coeff=reading)
    row = c.gains_row()
    assert row.size == 3 * 2 + 22
    P = _prepared(c)
    tail = P[P.size - 5 * 2:]
    np.testing.assert_array_equal(tail[:6], row[:6])  # a1, a2, Delta
    w1, w2 = ref.j_coeffs(G0, np.array([0.01, 0.03]), reading)
    np.testing.assert_allclose(tail[6:8], w1, rtol=1e-15)
    np.testing.assert_allclose(tail[8:10], w2, rtol=1e-15)
    with pytest.raises(ValueError, match="fit no joint count"):
        ft._engine.law_prepare(c.kernel_spec()[0], row[:-1], c.kernel_spec()[2], P)


def test_batch_recomputes_the_j_constants_from_each_gains_row():
    """Each row of a batch's gains is prepared on its own: a row with another Delta runs
    as a single run with that Delta, and a row longer than the gains (the constants the
    engine derives appended, as in older versions) is refused."""
    s = ft.paper_case(1)
    c = ft.make_controller("ftnsm", s.model, {})
    row = c.gains_row()
    rows = np.tile(row, (2, 1))
    rows[1, 5] = 0.02
    kw = dict(q0=np.tile(s.q0, (2, 1)), t_final=1.0, window=(0.0, 1.0), disturbance=s.disturbance, save_every=1)
    a = ft.simulate_batch(s.plant, c, s.reference, gains=rows, **kw)
    assert not np.array_equal(a.q[0], a.q[1])
    with pytest.raises(ValueError, match=r"gains must have shape \(2, 28\)"):
        ft.simulate_batch(s.plant, c, s.reference, gains=np.hstack([rows, np.zeros((2, 8))]), **kw)
    one = ft.simulate(s.plant, ft.make_controller("ftnsm", s.model, {"Delta": [0.01, 0.02]}), s.reference,
                      q0=s.q0, t_final=1.0, disturbance=s.disturbance)
    assert np.array_equal(a.q[1], one.q)


# ---------------------------------------------------------------------------
# sbar_switch
# ---------------------------------------------------------------------------
def test_sbar_switch_readings():
    z1 = np.array([0.004, -0.003])
    qd = np.zeros(2)
    # with z2 chosen so that sigma_bar_1 ~ 0 (but not exactly), 'tol' takes the power branch on joint 1
    sb_part = ref.chi(z1, G0) * (A1 * z1 + A2 * ref.sig(z1, G0.Theta3 / G0.Theta4))
    z2 = np.array([-sb_part[0] + 1e-8, 0.3])
    s_ign = ctrl(sbar_switch="ignore").sliding_variable(z1, z2, qd, qd)
    s_exact = ctrl(sbar_switch="exact").sliding_variable(z1, z2, qd, qd)
    s_tol = ctrl(sbar_switch="tol").sliding_variable(z1, z2, qd, qd)
    np.testing.assert_array_equal(s_ign, s_exact)  # float equality never holds here
    assert s_tol[1] == s_ign[1]
    assert s_tol[0] == pytest.approx(z2[0] + sb_part[0], rel=1e-12, abs=1e-15)  # the power branch: ~1e-8
    assert abs(s_ign[0] - s_tol[0]) > 1e-4
    # the power branch near z1 = 0 is guarded: finite sigma_dot
    z1 = np.array([1e-300, 0.0])
    for sb in ("exact", "tol"):
        d = ctrl(sbar_switch=sb).sliding_derivative(z1, [0.0, 1e-9], [0.0, 0.0], qd, qd, qd)
        assert np.isfinite(d).all()


# ---------------------------------------------------------------------------
# u_v (23) at |sigma_i| = Gamma
# ---------------------------------------------------------------------------
QD = np.array([0.3, -0.2])
DQD = np.zeros(2)  # so that z2 = dq - dq_d is exactly the sigma we construct
DDQD = np.array([-0.5, 0.2])


def u_v_through_api(c, s, h):
    """u_v recovered from the torque at z1 = 0 (so sigma = z2, S = 0, chi = 1,
    S_dot = (a1 + a2 j1) z2): M0^-1 (tau - b0) = ddq_d - S_dot - reach - u_v."""
    s = np.asarray(s, dtype=float)
    q, dq = QD.copy(), DQD + s
    tau, _ = c.output(0.0, q, dq, (QD, DQD, DDQD), np.asarray(h, float))
    j1, _ = c.j_coefficients()
    Sdot = (A1 + A2 * j1) * s
    acc = np.linalg.solve(NOMINAL.mass_matrix(q), tau - NOMINAL.bias(q, dq))
    opts = c.option_values()
    return DDQD - Sdot - ref.reach(s, G0, phi_switch=opts["phi_switch"],
                                   second_exponent=opts["second_exponent"]) - acc


@pytest.mark.parametrize("uv", ["linear", "printed", "corless"])
def test_u_v_matches_transcription(uv):
    c = ctrl(uv=uv)
    rng = np.random.default_rng(3)
    for _ in range(40):
        s = rng.uniform(-1, 1, 2) * 10.0 ** rng.uniform(-4, 0, 2)
        h = rng.uniform(0, 2, 2)
        got = u_v_through_api(c, s, h)
        want = ref.u_v(s, QD, DQD + s, h, G0, uv)
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-9)


def _K(s, h):
    dq = DQD + np.asarray(s, float)
    return h[0] + h[1] * (np.linalg.norm(QD) + dq @ dq)


@pytest.mark.parametrize("uv", ["linear", "corless"])
def test_u_v_continuous_at_gamma(uv):
    c = ctrl(uv=uv)
    Gam = G0.Gamma
    for h in ((0.5, 0.0), (0.003, 0.001), (2.0, 0.7)):
        for sign in (1.0, -1.0):
            pts = [Gam] if uv == "linear" else [Gam, Gam / _K([Gam, 0.0], h)]
            for p in pts:
                lo = u_v_through_api(c, [sign * p * (1 - 1e-10), 0.0], h)[0]
                hi = u_v_through_api(c, [sign * p, 0.0], h)[0]
                assert abs(hi - lo) < 1e-7 * max(1.0, abs(hi)), (h, p, lo, hi)
    # corless switches where K |sigma| = Gamma, not at |sigma| = Gamma (K = 0.5 here)
    h = (0.5, 0.0)
    at = u_v_through_api(c, [0.02, 0.0], h)[0]
    assert at == pytest.approx(0.5, rel=1e-8)


def test_u_v_jumps_with_printed():
    c = ctrl(uv="printed")
    Gam = G0.Gamma
    h = (0.5, 0.0)
    lo = u_v_through_api(c, [Gam * (1 - 1e-10), 0.0], h)[0]
    hi = u_v_through_api(c, [Gam, 0.0], h)[0]
    assert hi == pytest.approx(0.5, rel=1e-8)            # sign(sigma) K outside
    assert lo == pytest.approx(0.5**2 / Gam, rel=1e-6)   # sigma K^2 / Gamma^2 at the edge = K^2/Gamma = 25
    assert lo - hi > 20.0


# ---------------------------------------------------------------------------
# sigma_dot (16): analytic against finite differences along closed loops
# ---------------------------------------------------------------------------
def _event_mask(z1, s, extra=()):
    """Samples near a switching instant of any branch of (12)-(23) (and near a
    zero crossing, where the fractional powers are not smooth)."""
    nz = np.linalg.norm(z1, axis=1)
    ns = np.linalg.norm(s, axis=1)
    fs = [nz - 1, ns - 1, *extra]
    for i in range(z1.shape[1]):
        fs += [z1[:, i], np.abs(z1[:, i]) - 1, np.abs(z1[:, i]) - 0.01, s[:, i], np.abs(s[:, i]) - 1,
               np.abs(s[:, i]) - G0.Gamma]
    bad = np.zeros(nz.size, dtype=bool)
    for f in fs:
        for k in np.nonzero(np.diff(np.sign(f)))[0]:
            bad[max(0, k - 5):k + 7] = True
    return bad


def fd_check(c, res, plant, dist=None):
    """Max relative error of the analytic sigma_dot against a 4th-order central
    difference of sigma along ``res``, over the samples away from events."""
    dt = res.t[1] - res.t[0]
    N = res.t.size
    _, _, ddqd = REF.evaluate(res.t)
    d = np.zeros((N, 2)) if dist is None else dist.evaluate(res.t)
    s = np.array([c.sliding_variable(res.q[k], res.dq[k], res.q_ref[k], res.dq_ref[k]) for k in range(N)])
    ds = np.array([c.sliding_derivative(res.q[k], res.dq[k],
                                        plant.forward_dynamics(res.q[k], res.dq[k], res.tau[k] + d[k]),
                                        res.q_ref[k], res.dq_ref[k], ddqd[k]) for k in range(N)])
    fd = (-s[4:] + 8 * s[3:-1] - 8 * s[1:-3] + s[:-4]) / (12 * dt)
    an = ds[2:-2]
    err = np.abs(fd - an).max(axis=1) / np.maximum(1.0, np.abs(an).max(axis=1))
    keep = ~_event_mask(res.error, s)[2:-2]
    return err[keep], keep.sum()


@pytest.mark.parametrize("surface,theta_switch", [("ftnsm", "norm"), ("ftnsm", "element"),
                                                  ("huang_jia", "norm"), ("huang_jia", "element"),
                                                  ("ni", "norm"), ("ni", "element")])
def test_sigma_dot_matches_finite_differences(surface, theta_switch):
    # a start far enough away that ||z1|| and |z1_i| cross 1 (both Theta branches are used);
    # slow adaptation keeps K / Gamma, the boundary-layer gain, non-stiff at dt = 1 ms
    c = ctrl(surface=surface, theta_switch=theta_switch, gains=FTNSMGains(ell1=0.1, ell2=0.1))
    res = ft.simulate(TRUE, c, REF, q0=[1.4, -0.8], t_final=2.5, dt=1e-3)
    assert res.ok
    nz = np.linalg.norm(res.error, axis=1)
    assert nz.max() > 1.0 and nz.min() < 0.05
    err, used = fd_check(c, res, TRUE)
    assert used > 2000
    assert np.median(err) < 1e-8
    assert err.max() < 1e-3


# ---------------------------------------------------------------------------
# sigma_dot = designed reaching law + D along the true closed loop
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("opts", [{}, {"uv": "printed"}, {"uv": "corless"}, {"second_exponent": "phi"},
                                  {"phi_switch": "element"}, {"j_coeff": "printed"},
                                  {"theta_switch": "element"}, {"surface": "huang_jia"}, {"surface": "ni"}],
                         ids=opt_id)
def test_sigma_dot_is_reaching_law_plus_D(opts):
    """z2_dot = M^-1 (tau + d - b) - ddq_d. The law is designed so that with the
    nominal model sigma_dot = -reach - u_v; so along the true loop
    sigma_dot = -reach - u_v + D with D = M^-1 (tau + d - b) - M0^-1 (tau - b0).
    This checks u_a (chi_dot, sigma_d_dot, S_dot) against the surface."""
    c = ctrl(**opts)
    dist = PaperDisturbance()
    # a large start (chi_dot, Theta = Theta1/Theta2 in play); the printed u_v, whose inner gain
    # K^2/Gamma^2 grows with the estimates, diverges from there, so it starts from Table 1 case 1
    q0 = [0.5, 0.2] if opts.get("uv") == "printed" else [1.2, -0.6]
    res = ft.simulate(TRUE, c, REF, q0=q0, t_final=1.5, dt=1e-3, disturbance=dist)
    assert res.ok
    _, _, ddqd = REF.evaluate(res.t)
    d = dist.evaluate(res.t)
    o = c.option_values()
    worst = 0.0
    for k in range(0, res.t.size, 7):
        q, dq, tau, h = res.q[k], res.dq[k], res.tau[k], res.controller_state[k]
        ddq = TRUE.forward_dynamics(q, dq, tau + d[k])
        sdot = c.sliding_derivative(q, dq, ddq, res.q_ref[k], res.dq_ref[k], ddqd[k])
        s = c.sliding_variable(q, dq, res.q_ref[k], res.dq_ref[k])
        D = ddq - NOMINAL.forward_dynamics(q, dq, tau)
        want = (-ref.reach(s, G0, phi_switch=o["phi_switch"], second_exponent=o["second_exponent"])
                - ref.u_v(s, q, dq, h, G0, o["uv"]) + D)
        worst = max(worst, np.abs(sdot - want).max() / max(1.0, np.abs(want).max()))
        # and the adaptation law (24)
        _, dxc = c.output(res.t[k], q, dq, (res.q_ref[k], res.dq_ref[k], ddqd[k]), h)
        np.testing.assert_allclose(dxc, ref.adaptation(s, q, dq, h, G0), rtol=1e-12, atol=1e-14)
    assert worst < 1e-9


# ---------------------------------------------------------------------------
# closed-loop behaviour
# ---------------------------------------------------------------------------
def test_perfect_model_no_disturbance_converges():
    c = AdaptiveFTNSM(model=TRUE)
    res = ft.simulate(TRUE, c, REF, q0=[0.5, 0.2], t_final=12.0, dt=1e-3)
    assert res.ok
    e = np.abs(res.error)
    assert e[0].max() > 0.1
    assert e[res.t >= 10.0].max() < 1e-6
    assert e[-1].max() < e[res.t.searchsorted(6.0)].max()  # still shrinking


@pytest.mark.parametrize("opts", SINGLE_OPTIONS, ids=opt_id)
def test_every_option_bounded_30s_with_uncertainty(opts):
    c = ctrl(**opts)
    res = ft.simulate(TRUE, c, REF, q0=[0.5, 0.2], t_final=30.0, dt=1e-3, disturbance=PaperDisturbance(),
                      **hold_kw(opts))
    assert res.status == "ok", res.message
    assert res.t[-1] == pytest.approx(30.0)
    for name in ("q", "dq", "tau", "controller_state"):
        assert np.isfinite(getattr(res, name)).all()
    late = res.t >= 5.0
    assert np.abs(res.error[late]).max() < 0.3
    assert np.abs(res.tau).max() < 1e3
    assert (res.controller_state >= 0).all()  # the estimates of (24) stay non-negative from h0 >= 0


# ---------------------------------------------------------------------------
# singular points
# ---------------------------------------------------------------------------
# implicit + uv=printed is refused (tests/controllers/test_implicit.py)
ALL_COMBOS = [o for o in (dict(zip(OPTION_VALUES, vals)) for vals in itertools.product(*OPTION_VALUES.values()))
              if not (o["discretization"] == "implicit" and o["uv"] == "printed")]


def period_kw(opts):
    """output()'s control period: the implicit law is a sampled law and needs one."""
    return {"period": 1e-3} if opts.get("discretization") == "implicit" else {}


def hold_kw(opts):
    return {"hold": "zoh"} if opts.get("discretization") == "implicit" else {}


def singular_states():
    """(name, z1, z2) at each singular point of issue 3."""
    D, Gam = 0.01, G0.Gamma
    z1_s = np.array([0.02, -0.03])
    c_def = ctrl()
    s_part = c_def.sliding_variable(z1_s, np.zeros(2), np.zeros(2), np.zeros(2))
    yield "z1=0", np.zeros(2), np.array([0.2, -0.1])
    yield "z2=0", np.array([0.1, -0.2]), np.zeros(2)
    yield "on the reference", np.zeros(2), np.zeros(2)
    yield "sigma=0 (default surface)", z1_s, -s_part
    yield "|z1_i|=Delta", np.array([D, -D]), np.array([0.1, 0.0])
    yield "|z1_i|=Delta, z2=0", np.array([-D, 0.0]), np.zeros(2)
    yield "|sigma_i|=Gamma", np.zeros(2), np.array([Gam, -Gam])
    yield "||z1||=1", np.array([0.6, 0.8]), np.array([0.1, -0.1])
    yield "z1_i=1", np.array([1.0, 0.0]), np.zeros(2)
    yield "||sigma||=1", np.zeros(2), np.array([0.6, -0.8])
    yield "tiny z1", np.array([1e-300, -5e-324]), np.array([1e-300, 0.0])


@pytest.mark.parametrize("name,z1,z2", list(singular_states()), ids=[s[0] for s in singular_states()])
def test_finite_at_singular_points(name, z1, z2):
    # q_d = dq_d = 0 so that z1 = q - q_d and z2 = dq - dq_d are exactly the points above
    zero = np.zeros(2)
    ddqd = np.array([-0.1, 0.02])
    for opts in ALL_COMBOS:
        c = ctrl(**opts)
        for h in ((0.0, 0.0), (0.3, 0.2)):
            tau, dxc = c.output(0.0, z1, z2, (zero, zero, ddqd), np.array(h), **period_kw(opts))
            assert np.isfinite(tau).all() and np.isfinite(dxc).all(), (name, opts, h)
        s = c.sliding_variable(z1, z2, zero, zero)
        ds = c.sliding_derivative(z1, z2, ddqd + 0.1, zero, zero, ddqd)
        assert np.isfinite(s).all() and np.isfinite(ds).all(), (name, opts)


def test_exactly_on_reference_torque_is_nominal_inverse_dynamics():
    qd, dqd, ddqd = REF(0.0)
    for opts in ALL_COMBOS[::7]:
        tau, dxc = ctrl(**opts).output(0.0, qd, dqd, (qd, dqd, ddqd), np.zeros(2), **period_kw(opts))
        np.testing.assert_allclose(tau, NOMINAL.inverse_dynamics(qd, dqd, ddqd), rtol=1e-14, atol=1e-14)
        np.testing.assert_array_equal(dxc, [0.0, 0.0])


@pytest.mark.parametrize("opts", SINGLE_OPTIONS, ids=opt_id)
def test_start_on_reference_stays_on_it(opts):
    qd, dqd, _ = REF(0.0)
    c = AdaptiveFTNSM(model=TRUE, **opts)
    res = ft.simulate(TRUE, c, REF, q0=qd, dq0=dqd, t_final=1.0, dt=1e-3, xc0=np.zeros(2), **hold_kw(opts))
    assert res.ok
    assert np.isfinite(res.tau).all()
    np.testing.assert_array_equal(res.tau[0], TRUE.inverse_dynamics(qd, dqd, REF(0.0)[2]))
    # sigma = 0 is an equilibrium, but sig^varphi (varphi < 1) is not Lipschitz there: rounding
    # errors of 1e-16 are amplified to a band of about (alpha4 dt)^(1/(1-varphi)) ~ 1e-11
    if not hold_kw(opts):
        assert np.abs(res.error).max() < 1e-8
    else:
        # a sampled (zoh) law holds the torque over the period while the reference moves: that
        # alone leaves the reference by ~5e-7 rad in 1 s, for the explicit law as for the implicit
        ex = ft.simulate(TRUE, AdaptiveFTNSM(model=TRUE), REF, q0=qd, dq0=dqd, t_final=1.0, dt=1e-3,
                         xc0=np.zeros(2), hold="zoh")
        assert np.abs(res.error).max() < 1.1 * np.abs(ex.error).max() < 1e-6


# ---------------------------------------------------------------------------
# exact exponents (docs/paper-notes.md)
# ---------------------------------------------------------------------------
def test_switch_exponent_is_exact():
    hi = 9 / 7
    assert 0.5 + 9 / 14 - (9 / 14 - 0.5) != 1.0  # why: the literal formula misses 1
    assert switch_exponent(0.999, hi) == 1.0 and switch_exponent(0.0, hi) == 1.0
    assert switch_exponent(1.0, hi) == 0.5 + 0.5 * hi
    assert switch_exponent(1.0 + 1e-15, hi) == hi


def test_theta_exactly_one_below_switch_through_api():
    # z1 = 0 with z2 != 0: with Theta = 1 - 1e-16 the derivative |z1|^(Theta-1) would be inf
    c = ctrl()
    z2 = np.array([0.3, -0.2])
    ds = c.sliding_derivative(np.zeros(2), z2, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    j1, _ = c.j_coefficients()
    np.testing.assert_allclose(ds, (A1 + A2 * j1) * z2, rtol=1e-15)  # chi = 1, S_dot = (a1 + a2 j1) z2
    # and sig^Theta(z1) is z1 itself for small z1 (exactly: no rounding from a power)
    z1 = np.array([3e-3, -7e-4])
    s = c.sliding_variable(z1, np.zeros(2), np.zeros(2), np.zeros(2))
    j1, j2 = c.j_coefficients()
    want = ref.chi(z1, G0) * (A1 * z1 + A2 * (j1 * z1 + j2 * np.sign(z1) * z1 * z1))
    np.testing.assert_allclose(s, want, rtol=1e-15)


def test_theta_midpoint_at_unit_norm():
    c = ctrl()
    z1 = np.array([0.6, 0.8])  # ||z1|| == 1.0 exactly in floating point
    assert math.sqrt(z1 @ z1) == 1.0
    s = c.sliding_variable(z1, np.zeros(2), np.zeros(2), np.zeros(2))
    mid = (1 + 9 / 7) / 2
    want = ref.chi(z1, G0) * (A1 * ref.sig(z1, mid) + A2 * ref.sig(z1, 11 / 13))
    np.testing.assert_allclose(s, want, rtol=1e-14)
    for wrong in (1.0, 9 / 7):
        other = ref.chi(z1, G0) * (A1 * ref.sig(z1, wrong) + A2 * ref.sig(z1, 11 / 13))
        assert np.abs(s - other).max() > 1e-3


def test_phi_midpoint_at_unit_sigma_norm():
    c = ctrl()
    s = np.array([0.6, -0.8])  # ||sigma|| == 1 exactly
    h = (0.0, 0.0)
    # u_v = 0 when K = 0, so the recovered u_v is zero only if reach uses phi = (1 + 9/7)/2
    np.testing.assert_allclose(u_v_through_api(c, s, h), 0.0, atol=1e-12)
    for wrong in (1.0, 9 / 7):
        g = G0
        Omega = 1 + g.Psi - g.Psi * math.exp(-g.nu)
        alt = Omega * (g.alpha3 * ref.sig(s, wrong) + g.alpha4 * ref.sig(s, g.varphi) + g.alpha5 * s)
        assert np.abs(alt - ref.reach(s, G0)).max() > 1e-3


# ---------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("kw,pattern", [
    (dict(Theta1=8), r"Theta1 must be a positive odd integer, got 8"),
    (dict(Theta2=7.5), r"Theta2 must be a positive odd integer"),
    (dict(Theta3=-11), r"Theta3 must be a positive odd integer"),
    (dict(Theta4=True), r"Theta4 must be a positive odd integer"),
    (dict(phi1="9"), r"phi1 must be a positive odd integer"),
    (dict(phi2=0), r"phi2 must be a positive odd integer"),
    (dict(Theta1=7, Theta2=9), r"Theta1 must be an odd integer greater than Theta2 \(got 7, 9\)"),
    (dict(Theta1=7, Theta2=7), r"Theta1 must be an odd integer greater than Theta2"),
    (dict(Theta3=13, Theta4=11), r"Theta4 must be an odd integer greater than Theta3 \(got 11, 13\)"),
    (dict(phi1=5, phi2=7), r"phi1 must be an odd integer greater than phi2 \(got 5, 7\)"),
    (dict(varphi=1.0), r"varphi must satisfy 0 < varphi < 1, got 1\.0"),
    (dict(varphi=1.5), r"varphi must satisfy 0 < varphi < 1"),
    (dict(varphi=0.0), r"varphi must be > 0"),
    (dict(Lambda_c=0.5), r"Lambda_c must be >= 1"),
    (dict(Delta=0.0), r"Delta must be positive and finite"),
    (dict(Delta=(0.01, -0.01)), r"Delta must be positive and finite"),
    (dict(a1=(1.6, 0.0)), r"a1 must be positive and finite"),
    (dict(a2=math.nan), r"a2 must be positive and finite"),
    (dict(a1=[[1.0, 2.0]]), r"a1 must be positive and finite \(a scalar or one value per joint\)"),
    (dict(Gamma=0.0), r"Gamma must be > 0"),
    (dict(Gamma=-0.01), r"Gamma must be > 0"),
    (dict(Gamma=math.inf), r"Gamma must be finite"),
    (dict(sbar_tol=0.0), r"sbar_tol must be > 0"),
] + [(dict([(name, 0.0)]), rf"{name} must be > 0") for name in
     ("Lambda_a", "Lambda_b", "Psi", "nu", "mu", "alpha3", "alpha4", "alpha5", "ell1", "ell2", "d1", "d2")]
  + [(dict([(name, -1.0)]), rf"{name} must be > 0") for name in ("Lambda_a", "alpha5", "d2")]
  + [(dict([(name, math.nan)]), rf"{name} must be finite") for name in ("nu", "ell1")])
def test_gains_validation(kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        FTNSMGains(**kw)


def test_gains_type_errors_and_defaults():
    with pytest.raises(TypeError, match=r"alpha3 must be a real number"):
        FTNSMGains(alpha3="0.9")
    g = FTNSMGains()
    assert (g.Lambda_a, g.Lambda_b, g.Lambda_c, g.Theta1, g.Theta2, g.Theta3, g.Theta4) == (5, 2, 3, 9, 7, 11, 13)
    assert (g.phi1, g.phi2, g.varphi, g.Psi, g.nu, g.mu) == (9, 7, 0.7, 0.25, 4.5, 4)
    assert (g.alpha3, g.alpha4, g.alpha5, g.Gamma, g.ell1, g.ell2, g.d1, g.d2) == (0.9, 0.6, 0.6, 0.01, 1.4, 1.4, 1.5, 1.5)
    np.testing.assert_array_equal(g.per_joint("a1", 2), A1)
    np.testing.assert_array_equal(g.per_joint("a2", 2), A2)
    np.testing.assert_array_equal(g.per_joint("Delta", 2), DELTA)
    assert FTNSMGains(Theta1=9.0).Theta1 == 9 and isinstance(FTNSMGains(Theta1=9.0).Theta1, int)


def test_controller_validation():
    with pytest.raises(ValueError, match=r"AdaptiveFTNSM option uv must be one of 'linear', 'printed', 'corless'; got 'sat'"):
        ctrl(uv="sat")
    for opt in OPTION_VALUES:
        with pytest.raises(ValueError, match=rf"AdaptiveFTNSM option {opt} must be one of"):
            ctrl(**{opt: "nonsense"})
    with pytest.raises(ValueError, match=r"h0 must be >= 0 for every joint"):
        ctrl(h0=(-0.1, 0.0))
    with pytest.raises(ValueError, match=r"h0 must have length 2"):
        ctrl(h0=(0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match=r"FTNSM gain a1 must have length 2"):
        ctrl(gains=FTNSMGains(a1=(1.0, 2.0, 3.0)))
    with pytest.raises(TypeError, match=r"gains must be FTNSMGains"):
        ctrl(gains={"Gamma": 0.02})
    with pytest.raises(TypeError, match=r"model must be a plant"):
        AdaptiveFTNSM(model="two-link")
    c = ctrl(h0=(0.25, 0.5))
    np.testing.assert_array_equal(c.initial_state(), [0.25, 0.5])
    assert c.option_values()["h0"] == [0.25, 0.5]


@pytest.mark.parametrize("opts", [{}, {"j_coeff": "printed"}], ids=opt_id)
def test_paper_case_is_converged_in_dt(opts):
    """The Table 1 case 1 run at the paper's 1 ms step is the continuous-time closed loop:
    halving the step changes the trajectory by far less than the tracking error."""
    kw = dict(q0=[0.5, 0.2], t_final=10.0, disturbance=PaperDisturbance())
    a = ft.simulate(TRUE, ctrl(**opts), REF, dt=1e-3, **kw)
    b = ft.simulate(TRUE, ctrl(**opts), REF, dt=5e-4, **kw)
    assert a.ok and b.ok
    diff = np.abs(a.q - b.q[::2]).max()
    # ~1e-8 with the continuous default; ~2e-5 with printed j, whose sigma jumps at |z1_i| = Delta
    # (a discontinuous right-hand side costs RK4 its order at each crossing)
    assert diff < (1e-7 if not opts else 1e-4)
    assert diff < 1e-2 * np.abs(a.error[a.t >= 5]).max()
