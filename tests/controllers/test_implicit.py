"""The implicit (consistent) discretisation of the sampled FTNSM, ``discretization="implicit"``.

Checked against things computed separately here:

* an independent transcription of the implicit step, s = sigma_k - h R(s), solved with
  ``scipy.optimize.brentq`` (per joint, then on rho = ||s||) from the equations of
  ``tests/controllers/ftnsm_reference.py``;
* the residual of the full vector equation, and its uniqueness: the scalar function of
  rho has exactly one sign change on a fine grid, every per-joint equation is strictly
  increasing (and ``uv="printed"``, refused, is shown not to be);
* the torque and adaptation of ``output(period=h)`` against the explicit torque of the
  transcription with (sigma_k - s)/h in place of the reaching term;
* the h -> 0 limit: implicit minus explicit is O(h) on the paper's case 1;
* the real-time controller, batches and the Python-object loop against the compiled zoh
  simulation; gains files; the CLI; bad inputs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import fixedtime as ft
import ftnsm_reference as ref
from fixedtime import cli
from fixedtime.controllers import AdaptiveFTNSM, FTNSMGains
from fixedtime.controllers.factory import make_controller
from fixedtime.paper import paper_case
from fixedtime.plants import TwoLinkArm

G0 = FTNSMGains()
NOMINAL = TwoLinkArm.paper_nominal()
EPS = np.finfo(float).eps


# ---------------------------------------------------------------------------
# the independent transcription
# ---------------------------------------------------------------------------
def omega(rho, g=G0):
    return 1.0 + g.Psi - g.Psi * math.exp(-g.nu * rho ** g.mu)


def joint_residual(x, sk, h, w, K, ph_sample, g, phi_switch, second_exponent, uv):
    """x + h (w f(x) + u_v(x)) - sk for one joint, f from (21)-(22), u_v from (23)."""
    hi = g.phi1 / g.phi2
    ph = ref.switch(abs(x), hi) if phi_switch == "element" else ph_sample
    e2 = ph if second_exponent == "phi" else g.varphi
    f = g.alpha3 * ref.sig(x, ph) + g.alpha4 * ref.sig(x, e2) + g.alpha5 * x
    if uv == "corless":
        u = math.copysign(K, x) if K * abs(x) >= g.Gamma else x * K * K / g.Gamma
    elif abs(x) >= g.Gamma:
        u = math.copysign(K, x)
    elif uv == "linear":
        u = x * K / g.Gamma
    else:  # printed
        u = x / g.Gamma ** 2 * K * K
    return x + h * (w * f + u) - sk


def ref_step(sig_k, h, K, g=G0, phi_switch="norm", second_exponent="varphi", uv="linear"):
    """sigma_{k+1} by nested brentq: per joint for a fixed Omega, then rho = ||s(Omega(rho))||."""
    sig_k = np.asarray(sig_k, float)
    nsig = float(np.linalg.norm(sig_k))
    ph_sample = ref.switch(nsig, g.phi1 / g.phi2)
    args = (g, phi_switch, second_exponent, uv)

    def s_of(w):
        out = np.zeros_like(sig_k)
        for i, sk in enumerate(sig_k):
            if sk != 0.0:
                fn = lambda x: joint_residual(x, sk, h, w, K, ph_sample, *args)  # noqa: E731
                out[i] = brentq(fn, min(0.0, sk), max(0.0, sk), xtol=1e-300, rtol=4 * EPS, maxiter=2000)
        return out

    if nsig == 0.0:
        return np.zeros_like(sig_k)
    phi = lambda rho: rho - np.linalg.norm(s_of(omega(rho, g)))  # noqa: E731
    if phi(nsig) <= 0.0:
        return s_of(omega(nsig, g))
    rho = brentq(phi, 0.0, nsig, xtol=1e-300, rtol=4 * EPS, maxiter=2000)
    return s_of(omega(rho, g))


def vector_residual(s, sig_k, h, K, g=G0, phi_switch="norm", second_exponent="varphi", uv="linear"):
    """s - sigma_k + h R(s), R with Omega(||s||) and the sample's norm-switched phi."""
    ph_sample = ref.switch(float(np.linalg.norm(sig_k)), g.phi1 / g.phi2)
    w = omega(float(np.linalg.norm(s)), g)
    return np.array([joint_residual(x, 0.0, h, w, K, ph_sample, g, phi_switch, second_exponent, uv)
                     for x in s]) - np.asarray(sig_k, float)


GAM = G0.Gamma
STATES = [
    ("sigma=0", [0.0, 0.0]),
    ("one joint 0", [0.3, 0.0]),
    ("|sigma_i|=Gamma", [GAM, -GAM]),
    ("|sigma_1|=Gamma", [GAM, 0.4]),
    ("||sigma||=1", [1.0, 0.0]),
    ("||sigma||~1", [0.6, -0.8]),
    ("|sigma_i|=1 element", [1.0, -1.0]),
    ("tiny", [1e-12, -3e-15]),
    ("huge", [1e6, -1e6]),
    ("very huge", [1e8, 3.0]),
] + [(f"seeded {j}", list(v)) for j, v in enumerate(
    np.random.default_rng(19).choice([-1.0, 1.0], (12, 2)) * 10.0 ** np.random.default_rng(20).uniform(-6, 3, (12, 2)))]
KS = [0.0, 0.05, 3.0, 400.0]
HS = [1e-4, 1e-3, 1e-2]
OPTS = [dict(phi_switch=p, second_exponent=e, uv=u) for p in ("norm", "element") for e in ("varphi", "phi")
        for u in ("linear", "corless")]


def _id(o):
    return ",".join(f"{k}={v}" for k, v in o.items())


# ---------------------------------------------------------------------------
# the update: correctness, agreement with the transcription, uniqueness
# ---------------------------------------------------------------------------
@pytest.mark.parametrize("opts", OPTS, ids=_id)
def test_the_update_solves_the_implicit_equation_and_matches_the_scipy_transcription(opts):
    c = AdaptiveFTNSM(discretization="implicit", **opts)
    for name, sig in STATES:
        sig = np.array(sig)
        scale = float(np.linalg.norm(sig))
        for K in KS:
            for h in HS:
                s = c.implicit_step(sig, h, K)
                where = (name, K, h)
                assert np.isfinite(s).all(), where
                if scale == 0.0:
                    assert np.array_equal(s, [0.0, 0.0]), where  # exactly 0, not a rounding residue
                    continue
                # the sign of sigma_k and no overshoot: |s_i| <= |sigma_k,i|
                assert (np.sign(s) == np.sign(sig)).all() and (np.abs(s) <= np.abs(sig)).all(), where
                res = vector_residual(s, sig, h, K, **opts)
                assert np.abs(res).max() <= 1e-12 * scale, (where, res)
                np.testing.assert_allclose(s, ref_step(sig, h, K, **opts), rtol=1e-10, atol=1e-13 * scale,
                                           err_msg=str(where))


@pytest.mark.parametrize("opts", [OPTS[0], OPTS[-1]], ids=_id)
@pytest.mark.parametrize("name,sig", [STATES[2], STATES[4], STATES[6], STATES[8], STATES[12]],
                         ids=lambda v: v if isinstance(v, str) else "")
def test_the_implicit_equation_has_one_solution(opts, name, sig):
    """Scan the scalar equation in rho on a fine grid (one sign change) and every
    per-joint equation for a fixed Omega (strictly increasing)."""
    sig = np.array(sig)
    nsig = float(np.linalg.norm(sig))
    h, K = 1e-2, 3.0
    ph_sample = ref.switch(nsig, G0.phi1 / G0.phi2)
    args = (G0, opts["phi_switch"], opts["second_exponent"], opts["uv"])
    for w in (1.0, 1.0 + G0.Psi):
        for sk in sig[sig != 0.0]:
            x = np.linspace(min(0.0, sk), max(0.0, sk), 4001)
            gx = np.array([joint_residual(v, sk, h, w, K, ph_sample, *args) for v in x])
            assert (np.diff(gx) > 0).all(), (name, w, sk)

    def s_of(w):
        return np.array([0.0 if sk == 0.0 else
                         brentq(lambda x: joint_residual(x, sk, h, w, K, ph_sample, *args),
                                min(0.0, sk), max(0.0, sk), xtol=1e-300, rtol=4 * EPS) for sk in sig])

    rho = np.linspace(0.0, nsig, 801)
    phi = np.array([r - np.linalg.norm(s_of(omega(r))) for r in rho])
    assert phi[0] < 0.0 < phi[-1]
    assert (np.diff(np.sign(phi)) != 0).sum() == 1
    assert (np.diff(phi) > 0).all()  # strictly increasing, as the existence argument says


def test_uv_printed_would_make_the_implicit_step_ambiguous_and_is_refused():
    # with K > Gamma the printed boundary layer jumps down from K^2/Gamma to K at |s| = Gamma:
    # the per-joint equation then has three roots for some samples
    h, K, w, sk = 1e-3, 0.5, 1.0, 0.0151
    x = np.linspace(1e-6, sk, 20001)
    gx = np.array([joint_residual(v, sk, h, w, K, 1.0, G0, "norm", "varphi", "printed") for v in x])
    assert (np.diff(np.sign(gx)) != 0).sum() == 3
    with pytest.raises(ValueError, match="uv='printed'"):
        AdaptiveFTNSM(discretization="implicit", uv="printed")
    with pytest.raises(ValueError, match="uv"):
        make_controller("ftnsm", NOMINAL, {"discretization": "implicit", "uv": "printed"})


# ---------------------------------------------------------------------------
# the torque and the adaptation
# ---------------------------------------------------------------------------
def _torques(opts, z1, z2, xc, h):
    zero = np.zeros(2)
    ddqd = np.array([-0.1, 0.02])
    ce = AdaptiveFTNSM(model=NOMINAL, **opts)
    ci = AdaptiveFTNSM(model=NOMINAL, discretization="implicit", **opts)
    te, de = ce.output(0.0, z1, z2, (zero, zero, ddqd), xc)
    ti, di = ci.output(0.0, z1, z2, (zero, zero, ddqd), xc, period=h)
    return ce, te, de, ti, di


@pytest.mark.parametrize("opts", OPTS, ids=_id)
def test_the_torque_uses_the_implicit_increment_in_place_of_the_reaching_term(opts):
    rng = np.random.default_rng(5)
    for _ in range(12):
        z1 = rng.uniform(-1.5, 1.5, 2)
        z2 = rng.uniform(-2.0, 2.0, 2)
        xc = rng.uniform(0.0, 3.0, 2)
        h = float(rng.choice([1e-4, 1e-3, 1e-2]))
        ce, te, de, ti, di = _torques(opts, z1, z2, xc, h)
        g = ce.gains
        a1, a2, D = (ce.gains.per_joint(k, 2) for k in ("a1", "a2", "Delta"))
        sig = ref.sigma(z1, z2, g, a1, a2, D)
        K = xc[0] + xc[1] * (np.linalg.norm(z1) + z2 @ z2)
        s = ref_step(sig, h, K, **opts)
        # explicit: ... - reach(sigma_k) - u_v(sigma_k); implicit: ... - (sigma_k - s)/h
        explicit_v = ref.reach(sig, g, phi_switch=opts["phi_switch"], second_exponent=opts["second_exponent"]) \
            + ref.u_v(sig, z1, z2, xc, g, opts["uv"])
        expected = te + NOMINAL.mass_matrix(z1) @ (explicit_v - (sig - s) / h)
        np.testing.assert_allclose(ti, expected, rtol=1e-9, atol=1e-9 * np.abs(te).max())
        # implicit Euler of (24): the increment over h lands on the new estimates
        rho = np.linalg.norm(s)
        Gm = np.linalg.norm(z1) + z2 @ z2
        h1 = (xc[0] + h * g.ell1 * rho) / (1 + h * g.ell1 * g.d1)
        h2 = (xc[1] + h * g.ell2 * rho * Gm) / (1 + h * g.ell2 * g.d2)
        np.testing.assert_allclose(xc + h * di, [h1, h2], rtol=1e-12, atol=1e-15)


def test_the_implicit_output_tends_to_the_explicit_one_as_the_period_shrinks():
    z1, z2, xc = np.array([0.4, -0.3]), np.array([0.2, 0.5]), np.array([0.3, 0.1])
    errs = []
    for h in (1e-3, 1e-4, 1e-5, 1e-6):
        _, te, de, ti, di = _torques({}, z1, z2, xc, h)
        errs.append((np.abs(ti - te).max(), np.abs(di - de).max()))
    errs = np.array(errs)
    ratio = errs[:-1] / errs[1:]
    assert ((ratio > 8) & (ratio < 12)).all(), errs  # first order in h
    assert errs[-1, 0] < 1e-3


@pytest.mark.parametrize("z2", [np.array([1e8, -1e8]), np.array([1e6, 3.0]), np.array([0.0, 0.0]),
                                np.array([GAM, -GAM]), np.array([0.6, -0.8])])
def test_the_torque_is_finite_and_zero_sigma_gives_the_nominal_torque(z2):
    zero = np.zeros(2)
    ddqd = np.array([-0.1, 0.02])
    for opts in OPTS:
        c = AdaptiveFTNSM(model=NOMINAL, discretization="implicit", **opts)
        for xc in ((0.0, 0.0), (0.3, 0.2), (1e4, 1e3)):
            tau, dxc = c.output(0.0, zero, z2, (zero, zero, ddqd), np.array(xc), period=1e-3)
            assert np.isfinite(tau).all() and np.isfinite(dxc).all(), (z2, opts, xc)
            if not z2.any():
                np.testing.assert_allclose(tau, NOMINAL.inverse_dynamics(zero, zero, ddqd), rtol=1e-14, atol=1e-14)
                # implicit Euler of pure leakage: h' = h / (1 + period ell d)
                ld = np.array([G0.ell1 * G0.d1, G0.ell2 * G0.d2])
                np.testing.assert_allclose(dxc, -np.array(xc) * ld / (1 + 1e-3 * ld), rtol=1e-12, atol=0)


# ---------------------------------------------------------------------------
# the closed loop: h -> 0 on the paper's case 1, real time, batch, CLI
# ---------------------------------------------------------------------------
S1 = paper_case(1)


def test_implicit_minus_explicit_is_first_order_in_h_on_the_paper_case_1():
    ce = make_controller("ftnsm", S1.model, {})
    ci = make_controller("ftnsm", S1.model, {"discretization": "implicit"})
    diffs = []
    for h in (2e-3, 1e-3, 5e-4, 2.5e-4):
        kw = dict(q0=S1.q0, t_final=1.0, dt=h, disturbance=S1.disturbance, hold="zoh")
        re = ft.simulate(S1.plant, ce, S1.reference, **kw)
        ri = ft.simulate(S1.plant, ci, S1.reference, **kw)
        assert re.ok and ri.ok
        diffs.append(np.abs(re.q - ri.q).max())
    ratios = np.array(diffs[:-1]) / np.array(diffs[1:])
    assert ((ratios > 1.6) & (ratios < 2.6)).all(), (diffs, ratios)
    assert diffs[-1] < 1e-4


def test_a_two_step_control_period_uses_the_period_not_the_step():
    # the law's h is the control period (every * dt): the real-time tick at period 2 ms agrees
    c = make_controller("ftnsm", S1.model, {"discretization": "implicit"})
    r = ft.simulate(S1.plant, c, S1.reference, q0=S1.q0, t_final=0.5, disturbance=S1.disturbance,
                    control_period=2e-3)
    rt = ft.RealTimeController(c, S1.reference, 2e-3)
    for k in range(0, len(r.t), 2):
        assert np.array_equal(rt.step(r.t[k], r.q[k], r.dq[k]), r.tau[k])


def test_batch_with_per_run_discretization_codes_equals_single_runs():
    ce = make_controller("ftnsm", S1.model, {})
    ci = make_controller("ftnsm", S1.model, {"discretization": "implicit"})
    q0 = np.array([[0.5, 0.2], [1.0, -0.5], [0.5, 0.2]])
    codes = np.stack([ce.kernel_spec()[2], ci.kernel_spec()[2], ci.kernel_spec()[2]])
    assert codes[1, -1] == 1 and codes[0, -1] == 0  # discretization is the last code
    kw = dict(t_final=0.5, disturbance=S1.disturbance, hold="zoh")
    b = ft.simulate_batch(S1.plant, ce, S1.reference, q0=q0, options=codes, save_every=1, window=None, **kw)
    for j, c in enumerate((ce, ci, ci)):
        r = ft.simulate(S1.plant, c, S1.reference, q0=q0[j], **kw)
        assert np.array_equal(b.q[j], r.q) and np.array_equal(b.tau[j], r.tau)
    # option arrays written before the option existed (7 codes) still run, as explicit
    old = ft.simulate_batch(S1.plant, ce, S1.reference, q0=q0[:1], options=codes[:1, :7], save_every=1,
                            window=None, **kw)
    assert np.array_equal(old.q[0], b.q[0])


def test_metadata_names_the_discretization():
    c = make_controller("ftnsm", S1.model, {"discretization": "implicit"})
    assert c.describe()["options"]["discretization"] == "implicit"
    r = ft.simulate(S1.plant, c, S1.reference, q0=S1.q0, t_final=0.05, hold="zoh")
    assert r.settings["options"]["discretization"] == "implicit"
    assert AdaptiveFTNSM().describe()["options"]["discretization"] == "explicit"


def run_cli(args, capsys):
    rc = cli.main(args)
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_runs_the_implicit_law_sampled_and_refuses_it_continuous(tmp_path, capsys):
    out = tmp_path / "r.npz"
    rc, stdout, err = run_cli(["simulate", "--set", "discretization=implicit", "--hold", "zoh", "--t-final", "0.2",
                               "--out", str(out)], capsys)
    assert rc == 0, err
    assert ft.Result.load(out).settings["options"]["discretization"] == "implicit"
    rc, _, err = run_cli(["simulate", "--set", "discretization=implicit", "--control-period", "2e-3",
                          "--t-final", "0.2"], capsys)
    assert rc == 0, err
    rc, stdout, err = run_cli(["simulate", "--set", "discretization=implicit", "--t-final", "0.2"], capsys)
    assert rc == 2
    line = err.strip()
    assert "\n" not in line and "Traceback" not in err
    assert "--hold 'zoh'" in line and "--control-period" in line and "sampled" in line
    rc, _, err = run_cli(["simulate", "--set", "discretization=semi", "--hold", "zoh", "--t-final", "0.2"], capsys)
    assert rc == 2 and "explicit|implicit" in err


# ---------------------------------------------------------------------------
# bad inputs
# ---------------------------------------------------------------------------
def test_bad_inputs_are_refused_with_the_fix_named():
    ci = make_controller("ftnsm", S1.model, {"discretization": "implicit"})
    ce = make_controller("ftnsm", S1.model, {})
    with pytest.raises(ValueError, match="sampled-controller discretisation.*hold 'zoh' or a control_period"):
        ft.simulate(S1.plant, ci, S1.reference, q0=S1.q0, t_final=0.1)
    with pytest.raises(ValueError, match="sampled-controller"):
        ft.simulate_batch(S1.plant, ci, S1.reference, q0=[S1.q0], t_final=0.1)
    codes = np.stack([ce.kernel_spec()[2], ci.kernel_spec()[2]])
    with pytest.raises(ValueError, match="options row 1: .*sampled-controller"):
        ft.simulate_batch(S1.plant, ce, S1.reference, q0=[S1.q0, S1.q0], options=codes, t_final=0.1)
    printed = codes.copy()
    printed[1, list(AdaptiveFTNSM.OPTIONS).index("uv")] = 1
    with pytest.raises(ValueError, match="options row 1: .*uv='printed'"):
        ft.simulate_batch(S1.plant, ce, S1.reference, q0=[S1.q0, S1.q0], options=printed, t_final=0.1, hold="zoh")
    zero = np.zeros(2)
    with pytest.raises(ValueError, match=r"output\(\.\.\., period=h\)"):
        ci.output(0.0, S1.q0, zero, (zero, zero, zero))
    with pytest.raises(ValueError, match="period"):
        ci.output(0.0, S1.q0, zero, (zero, zero, zero), period=0.0)
    with pytest.raises(ValueError, match="discretization"):
        AdaptiveFTNSM(discretization="trapezoidal")
    with pytest.raises(ValueError, match="K"):
        ci.implicit_step([0.1, 0.2], 1e-3, -1.0)
    with pytest.raises(ValueError, match="period"):
        ci.implicit_step([0.1, 0.2], -1e-3, 1.0)


def test_a_gains_file_carries_the_discretization(tmp_path):
    from fixedtime.controllers.gains_file import read_gains_toml, write_gains_toml

    p = write_gains_toml(tmp_path / "g.toml", "ftnsm", {"Gamma": 0.02, "discretization": "implicit"})
    name, settings = read_gains_toml(p)
    c = make_controller(name, NOMINAL, settings)
    assert c.discretization == "implicit" and c.gains.Gamma == 0.02
    bad = write_gains_toml(tmp_path / "b.toml", "ftnsm", {"discretization": "implicit", "uv": "printed"})
    with pytest.raises(ValueError, match="uv"):
        read_gains_toml(bad)


def test_the_python_object_loop_runs_the_implicit_law_as_the_compiled_loop():
    from python_loop import NoKernel

    kw = dict(q0=S1.q0, t_final=0.3, disturbance=S1.disturbance, control_period=2e-3)
    a = ft.simulate(S1.plant, make_controller("ftnsm", S1.model, {"discretization": "implicit"}), S1.reference, **kw)
    b = ft.simulate(NoKernel(S1.plant), make_controller("ftnsm", NoKernel(S1.model), {"discretization": "implicit"}),
                    S1.reference, **kw)
    assert a.ok and b.ok
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-12 * np.abs(a.tau).max())
    np.testing.assert_allclose(b.controller_state, a.controller_state, rtol=0, atol=1e-12)
