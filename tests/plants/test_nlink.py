"""n-DOF: the n-link arm in the closed loop, per-joint gains, and the Python-level loop.

The Python loop (fixedtime._pyloop, used for plants without a compiled model) must give
the compiled loop's answer: a TwoLinkArm / NLinkPlanarArm wrapped so that it has no
kernel_spec goes through the Python loop, the plain one through the kernel.
"""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime import (ANFTSMC, ANFTSMCGains, AdaptiveFTNSM, ComputedTorque, CTCGains, FTNSMGains,
                       PaperDisturbance, PaperReference, SinusoidReference, TwoLinkArm, simulate)
from fixedtime.controllers.factory import make_controller
from fixedtime.disturbances import SinusoidalDisturbance
from fixedtime.plants import NLinkPlanarArm
from python_loop import NoKernel


def assert_same_run(a, b, tol=1e-12):
    assert a.status == b.status and a.t_stop == b.t_stop
    assert a.q.shape == b.q.shape
    np.testing.assert_array_equal(a.t, b.t)
    for name in ("q", "dq", "controller_state", "q_ref", "dq_ref"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=tol, err_msg=name)
    scale = max(1.0, np.abs(a.tau).max())
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=tol * scale, err_msg="tau")
    np.testing.assert_allclose(b.sigma_norm, a.sigma_norm, rtol=0, atol=tol * 10, err_msg="sigma_norm")


SETTINGS = [
    pytest.param({}, id="stage"),
    pytest.param({"hold": "zoh"}, id="zoh"),
    pytest.param({"control_period": 0.004, "delay": True, "torque_limit": 15.0, "anti_windup": "freeze"},
                 id="sampled-delay-saturated-freeze"),
    pytest.param({"noise_q": 1e-3, "noise_dq": 1e-2, "quantization": 1e-4, "seed": 7}, id="noise"),
]


@pytest.mark.parametrize("kw", SETTINGS)
@pytest.mark.parametrize("name", ["ftnsm", "anftsmc", "ctc"])
def test_python_loop_equals_compiled_loop(name, kw):
    true, nom = TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()
    run = dict(q0=[0.5, 0.2], t_final=1.0, disturbance=PaperDisturbance(), **kw)
    a = simulate(true, make_controller(name, nom), PaperReference(), **run)
    b = simulate(NoKernel(true), make_controller(name, NoKernel(nom)), PaperReference(), **run)
    assert a.ok
    assert b.wall_time > 10 * a.wall_time  # b really went through the Python loop
    assert_same_run(a, b)
    if kw.get("torque_limit"):
        assert np.abs(b.tau).max() == pytest.approx(15.0)  # the limit was active


def test_python_loop_only_model_without_kernel():
    # a compiled plant with a Python-only nominal model also takes the Python loop
    true, nom = TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()
    run = dict(q0=[1.0, -0.5], t_final=0.5, disturbance=PaperDisturbance())
    a = simulate(true, AdaptiveFTNSM(nom), PaperReference(), **run)
    b = simulate(true, AdaptiveFTNSM(NoKernel(nom)), PaperReference(), **run)
    assert_same_run(a, b)


@pytest.mark.parametrize("status_case", ["diverged", "non-finite"])
def test_python_loop_status_and_stop(status_case):
    true, nom = TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal()
    ref = PaperReference()
    if status_case == "diverged":
        # ANFTSMC with the printed sign convention is positive feedback (docs/paper-notes.md)
        mk = lambda m: ANFTSMC(m, sign_convention="printed")  # noqa: E731
        run = dict(q0=[0.5, 0.2], t_final=3.0, bound=50.0)
    else:
        mk = lambda m: ComputedTorque(m)  # noqa: E731
        run = dict(q0=[0.5, 0.2], dq0=[1e200, 0.0], t_final=0.5)  # overflows to inf in the first step
    a = simulate(true, mk(nom), ref, **run)
    with np.errstate(over="ignore", invalid="ignore"):
        b = simulate(NoKernel(true), mk(NoKernel(nom)), ref, **run)
    assert a.status == status_case
    assert b.status == a.status and b.t_stop == a.t_stop and len(b.t) == len(a.t)
    np.testing.assert_allclose(b.q, a.q, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("n, name", [(3, "ftnsm"), (3, "anftsmc"), (3, "ctc"), (6, "ftnsm")])
def test_nlink_python_loop_equals_compiled(n, name):
    # n = 6 kept short: the compiled n-link Coriolis costs O(n^6) (see the report)
    arm = NLinkPlanarArm.uniform(n, mass=1.0, length=0.4, inertia=0.5)
    nom = arm.scaled(mass=0.9, inertia=0.9)
    ref = SinusoidReference(offset=np.linspace(0.3, -0.3, n), amplitude=0.2, omega=1.0)
    dist = SinusoidalDisturbance(amplitude=np.full(n, 0.3), omega=np.arange(1, n + 1))
    run = dict(q0=np.linspace(0.4, -0.2, n), t_final=0.5 if n <= 3 else 0.1, disturbance=dist)
    a = simulate(arm, make_controller(name, nom), ref, **run)
    b = simulate(NoKernel(arm), make_controller(name, NoKernel(nom)), ref, **run)
    assert a.ok
    assert_same_run(a, b)


def test_nlink_two_links_closed_loop_is_the_paper_loop():
    p = TwoLinkArm.paper_true().params
    q = TwoLinkArm.paper_nominal().params
    arm = NLinkPlanarArm((p.m1, p.m2), (p.l1, p.l2), (p.J1, p.J2), p.g)
    nom = NLinkPlanarArm((q.m1, q.m2), (q.l1, q.l2), (q.J1, q.J2), q.g)
    run = dict(q0=[0.5, 0.2], t_final=2.0, disturbance=PaperDisturbance())
    a = simulate(TwoLinkArm.paper_true(), AdaptiveFTNSM(TwoLinkArm.paper_nominal()), PaperReference(), **run)
    b = simulate(arm, AdaptiveFTNSM(nom), PaperReference(), **run)
    assert_same_run(a, b, tol=1e-11)


@pytest.mark.parametrize("n", [3, 4])
def test_ftnsm_tracks_nlink(n):
    # the paper's gains (scalar a1, a2 broadcast) on an n-link arm with rotor inertia like the paper's
    arm = NLinkPlanarArm.uniform(n, mass=1.0, length=0.5, inertia=6.0)
    nom = arm.scaled(mass=5 / 6, inertia=5 / 6)
    ref = SinusoidReference(offset=np.zeros(n), amplitude=0.2, omega=0.7)
    res = simulate(arm, AdaptiveFTNSM(nom), ref, q0=np.full(n, 0.3), t_final=4.0)
    assert res.ok
    assert np.abs(res.error[0]).max() == pytest.approx(0.3)
    late = np.abs(res.error[res.t >= 3.0]).max(axis=0)
    # joint 1 carries the whole arm's gravity error (1/6 of ~30 N m): a steady error of
    # ~0.065 rad, like the 0.086 rad the same gains leave on the paper's own arm (case 1,
    # t in [4, 5] s); the other joints track to ~1e-2
    assert late[0] < 0.1
    assert late[1:].max() < 0.02


def test_per_joint_gains_and_broadcast():
    arm = NLinkPlanarArm.uniform(3)
    a = ComputedTorque(arm, CTCGains(Kp=100.0, Kd=(10.0, 20.0, 30.0)))
    g = a.kernel_spec()[1]
    np.testing.assert_array_equal(g, [100, 100, 100, 10, 20, 30])
    f = AdaptiveFTNSM(arm, FTNSMGains(a1=2.0))
    np.testing.assert_array_equal(f.kernel_spec()[1][:6], [2, 2, 2, 0.7, 0.7, 0.7])  # a2: joint-1 value
    two = AdaptiveFTNSM(TwoLinkArm.paper_nominal())
    np.testing.assert_array_equal(two.kernel_spec()[1][:4], [1.6, 1.7, 0.7, 1.3])  # the paper's two joints


@pytest.mark.parametrize("make, gain", [
    (lambda m: ComputedTorque(m, CTCGains(Kp=(1.0, 2.0))), "CTC gain Kp"),
    (lambda m: ComputedTorque(m, CTCGains(Kd=(1.0, 2.0, 3.0, 4.0))), "CTC gain Kd"),
    (lambda m: AdaptiveFTNSM(m, FTNSMGains(a1=(1.0, 2.0))), "FTNSM gain a1"),
    (lambda m: AdaptiveFTNSM(m, FTNSMGains(a2=(1.0, 2.0))), "FTNSM gain a2"),
    (lambda m: AdaptiveFTNSM(m, FTNSMGains(Delta=(0.01, 0.02))), "FTNSM gain Delta"),
    (lambda m: ANFTSMC(m, ANFTSMCGains(k=(1.0, 2.0))), "ANFTSMC gain k"),
    (lambda m: ANFTSMC(m, ANFTSMCGains(lambda2=(1.0, 2.0))), "ANFTSMC gain lambda2"),
])
def test_wrong_gain_length_names_the_gain(make, gain):
    with pytest.raises(ValueError, match=f"{gain} must have length 3"):
        make(NLinkPlanarArm.uniform(3))
