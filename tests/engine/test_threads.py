"""simulate_batch gives the same bits whatever its thread count, and a batch row is the
single simulate() run of that row, bit for bit.

The engine keeps no global or static mutable state and every run works on its own
buffers (ft_engine.h), so splitting a batch over threads cannot change a number. These
tests compare with ``np.testing.assert_array_equal`` (exact, NaN == NaN), over the
metrics and the saved trajectories, with measurement noise (the counter-based
generator is a pure function of seed, sample, joint and stream), with B not divisible
by the thread count, with runs that diverge, and on a URDF robot.
"""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime import AdaptiveFTNSM, PaperDisturbance, PaperReference, TwoLinkArm, simulate, simulate_batch
from fixedtime.controllers.anftsmc import ANFTSMC
from fixedtime.controllers.ctc import ComputedTorque

TRUE = TwoLinkArm.paper_true()
NOMINAL = TwoLinkArm.paper_nominal()
REF = PaperReference()

METRICS = ("status", "t_stop", "rms_error", "max_error", "convergence_time", "effort", "peak_tau", "tv_tau",
           "sigma_time")
TRAJ = ("t", "q", "dq", "tau", "controller_state", "q_ref", "dq_ref", "sigma_norm")


def assert_same_batch(a, b):
    for name in METRICS + TRAJ:
        x, y = getattr(a, name), getattr(b, name)
        if x is None or y is None:
            assert x is None and y is None, name
            continue
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y), err_msg=name)


def q0_rows(B, seed=0):
    rng = np.random.default_rng(seed)
    return np.array([0.5, -0.4]) + rng.uniform(-0.6, 0.6, (B, 2))


RUN = dict(t_final=0.6, dt=1e-3, window=(0.0, 0.6), save_every=7, disturbance=PaperDisturbance(),
           noise_q=(1e-4, 2e-4), noise_dq=(1e-3, 1e-3), seed=11)


@pytest.mark.parametrize("ctrl", [AdaptiveFTNSM(model=NOMINAL), ANFTSMC(model=NOMINAL),
                                  ComputedTorque(model=NOMINAL),
                                  AdaptiveFTNSM(model=NOMINAL, discretization="implicit")],
                         ids=["ftnsm", "anftsmc", "ctc", "ftnsm-implicit"])
def test_threads_give_the_same_bits(ctrl):
    B = 7  # not divisible by 2 nor by 3
    kw = dict(RUN, hold="zoh") if getattr(ctrl, "discretization", "") == "implicit" else RUN
    one = simulate_batch(TRUE, ctrl, REF, q0=q0_rows(B), threads=1, **kw)
    assert one.q.shape[0] == B and one.q.shape[1] > 10
    assert np.isfinite(one.q).all()
    for threads in (2, 3):
        assert_same_batch(one, simulate_batch(TRUE, ctrl, REF, q0=q0_rows(B), threads=threads, **kw))
    # the noise is there: without it the runs differ
    quiet = simulate_batch(TRUE, ctrl, REF, q0=q0_rows(B), threads=1, **dict(kw, noise_q=0.0, noise_dq=0.0))
    assert np.abs(quiet.q - one.q).max() > 0


def test_threads_with_diverging_rows_and_gains_rows():
    """Rows that end early (the printed ANFTSMC diverges) next to rows that do not:
    the statuses and what each row kept are the same on 1, 2 and 3 threads."""
    B = 5
    ctrls = [ANFTSMC(model=NOMINAL, sign_convention=s) for s in ("printed", "standard", "printed", "outside",
                                                                 "standard")]
    kw = dict(RUN, t_final=1.5, window=(0.0, 1.5), bound=20.0)
    one = simulate_batch(TRUE, ctrls, REF, q0=q0_rows(B, 3), threads=1, **kw)
    assert set(np.asarray(one.status).tolist()) >= {"ok", "diverged"}
    for threads in (2, 3):
        assert_same_batch(one, simulate_batch(TRUE, ctrls, REF, q0=q0_rows(B, 3), threads=threads, **kw))


def test_batch_row_is_simulate_bit_for_bit():
    B = 4
    c = AdaptiveFTNSM(model=NOMINAL)
    kw = {k: v for k, v in RUN.items() if k not in ("window", "save_every", "seed")}
    Q0 = q0_rows(B, 5)
    b = simulate_batch(TRUE, c, REF, q0=Q0, threads=3, save_every=1, seed=40, window=None, **kw)
    for k in range(B):
        r = simulate(TRUE, c, REF, q0=Q0[k], seed=40 + k, **kw)  # row b uses seed + b
        assert r.status == b.status[k]
        # one time axis and one reference for the batch
        for name in ("t", "q_ref", "dq_ref"):
            np.testing.assert_array_equal(getattr(b, name), getattr(r, name), err_msg=name)
        for name in ("q", "dq", "tau", "controller_state"):
            np.testing.assert_array_equal(getattr(b, name)[k], getattr(r, name), err_msg=f"row {k} {name}")


# ---------------------------------------------------------------------------------------
# a URDF robot (the tree family)
# ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def robot_case():
    pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")
    from fixedtime.robots import robot_case as make

    try:
        return make("ur5")
    except ImportError as exc:
        pytest.skip(str(exc))


def test_threads_on_a_robot(robot_case):
    from fixedtime.controllers.factory import make_controller

    case = robot_case
    ctrl = make_controller("ftnsm", case.model)
    n = case.plant.n_dof
    rng = np.random.default_rng(2)
    B = 5
    Q0 = case.q0 + rng.uniform(-0.05, 0.05, (B, n))
    plants = [case.plant.scaled(mass=s) for s in (0.9, 1.0, 1.1, 1.2, 0.8)]
    kw = dict(t_final=0.3, dt=1e-3, disturbance=case.disturbance, save_every=5, window=None,
              noise_q=1e-4, noise_dq=1e-3, seed=3)
    one = simulate_batch(plants, ctrl, case.reference, q0=Q0, threads=1, **kw)
    assert np.isfinite(one.q).all()
    for threads in (2, 3):
        assert_same_batch(one, simulate_batch(plants, ctrl, case.reference, q0=Q0, threads=threads, **kw))
    kw1 = {k: v for k, v in kw.items() if k not in ("save_every", "window", "seed")}
    b = simulate_batch(plants, ctrl, case.reference, q0=Q0, threads=2, save_every=1, window=None, seed=3, **kw1)
    r = simulate(plants[3], ctrl, case.reference, q0=Q0[3], seed=6, **kw1)
    np.testing.assert_array_equal(b.q[3], r.q)
    np.testing.assert_array_equal(b.tau[3], r.tau)
