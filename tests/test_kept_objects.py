"""Objects own what they need: a bound method a user keeps works after its owner is
dropped and collected, and a copy of a stateful object is independent of it.

The table ``KEPT`` holds, for every public class of ``fixedtime`` (``__all__``), a
way to build one and the bound methods a user may keep with the arguments to call
them with. Each method's answer from a kept method, after ``del`` and
``gc.collect()``, must equal the answer of a fresh object; the real-time step is
kept across block refills, with inputs that leave its fast path, and in a worker
thread."""

from __future__ import annotations

import copy
import gc
import inspect
import re
import threading
import weakref

import numpy as np
import pytest

import fixedtime as ft

Q = np.array([0.3, -0.2])
DQ = np.array([0.1, 0.4])
T = np.linspace(0.0, 1.0, 5)


def _rt():
    return ft.RealTimeController(ft.AdaptiveFTNSM(), ft.PaperReference(), period=1e-3, block=16)


def _result():
    s = ft.paper_case(1)
    return ft.simulate(s.plant, ft.ComputedTorque(s.model), s.reference, q0=s.q0, t_final=0.05)


def _batch():
    s = ft.paper_case(1)
    return ft.simulate_batch(s.plant, ft.ComputedTorque(s.model), s.reference, q0=np.array([s.q0, s.q0 * 0.5]),
                             t_final=0.05, window=(0.0, 0.05), save_every=1)


#: class name -> (factory, [(method name, args), ...]); classes whose instances have no
#: method worth keeping (options, statuses, gains) list none and are only built
KEPT = {
    "TwoLinkArm": (ft.TwoLinkArm, [("mass_matrix", (Q,)), ("bias", (Q, DQ)),
                                   ("forward_dynamics", (Q, DQ, np.ones(2)))]),
    "TwoLinkParams": (ft.TwoLinkParams, []),
    "NLinkPlanarArm": (lambda: ft.NLinkPlanarArm(masses=[1.0, 1.0], lengths=[1.0, 1.0]),
                       [("mass_matrix", (Q,)), ("gravity", (Q,))]),
    "ComputedTorque": (lambda: ft.ComputedTorque(ft.TwoLinkArm()), [("initial_state", ())]),
    "AdaptiveFTNSM": (ft.AdaptiveFTNSM, [("initial_state", ())]),
    "ANFTSMC": (ft.ANFTSMC, [("initial_state", ())]),
    "CTCGains": (ft.CTCGains, []),
    "FTNSMGains": (ft.FTNSMGains, []),
    "ANFTSMCGains": (ft.ANFTSMCGains, []),
    "PaperReference": (ft.PaperReference, [("evaluate", (T,))]),
    "ConstantReference": (lambda: ft.ConstantReference([0.1, 0.2]), [("evaluate", (T,))]),
    "SinusoidReference": (lambda: ft.SinusoidReference(amplitude=[1.0, 0.5], omega=[1.0, 2.0], offset=[0.0, 0.1]),
                          [("evaluate", (T,))]),
    "QuinticReference": (lambda: ft.QuinticReference([0.0, 0.0], [1.0, -1.0], 1.0), [("evaluate", (T,))]),
    "CallableReference": (lambda: ft.CallableReference(lambda t: ([np.sin(t)], [np.cos(t)], [-np.sin(t)]), n_dof=1),
                          [("evaluate", (T,))]),
    "PaperDisturbance": (ft.PaperDisturbance, [("evaluate", (T,))]),
    "ZeroDisturbance": (lambda: ft.ZeroDisturbance(2), [("evaluate", (T,))]),
    "SinusoidalDisturbance": (lambda: ft.SinusoidalDisturbance(amplitude=[1.0, 2.0], omega=[1.0, 3.0]),
                              [("evaluate", (T,))]),
    "ScaledDisturbance": (lambda: ft.ScaledDisturbance(ft.PaperDisturbance(), 0.5), [("evaluate", (T,))]),
    "CallableDisturbance": (lambda: ft.CallableDisturbance(lambda t: np.array([t, 1.0]), n_dof=2),
                            [("evaluate", (T,))]),
    "RunOptions": (ft.RunOptions, []),
    "Status": (lambda: ft.Status.OK, []),
    "Result": (_result, [("summary", ())]),
    "BatchResult": (_batch, [("run", (1,))]),
    "RealTimeController": (_rt, [("step", (0.0, Q, DQ))]),
}


def _public_classes():
    return sorted(name for name in ft.__all__ if inspect.isclass(getattr(ft, name))
                  and name != "PinocchioRobot")


def test_the_table_covers_every_public_class():
    assert sorted(KEPT) == _public_classes()


def _same(a, b):
    if isinstance(a, str):  # a summary: the same but for the wall time it reports
        return re.sub(r"wall=\S+ \w+", "", a) == re.sub(r"wall=\S+ \w+", "", b)
    if isinstance(a, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, ft.Result):
        return np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(a, b)
    return a == b


@pytest.mark.parametrize("name", sorted(k for k, v in KEPT.items() if v[1]))
def test_a_kept_bound_method_outlives_its_owner(name):
    factory, methods = KEPT[name]
    for meth, args in methods:
        expected = getattr(factory(), meth)(*args)
        if isinstance(expected, np.ndarray):
            expected = expected.copy()
        obj = factory()
        owner = weakref.ref(obj) if type(obj).__weakrefoffset__ else None
        kept = getattr(obj, meth)
        del obj
        gc.collect()
        got = kept(*args)
        assert _same(got, expected), f"{name}.{meth}"
        if owner is not None:
            # the method keeps the object it needs: nothing was freed under it
            assert owner() is not None or not hasattr(kept, "__self__")


def _ticks(step, k0, k1, q, dq):
    return [np.array(step(k * 1e-3, q, dq)) for k in range(k0, k1)]


def test_a_kept_real_time_step_runs_across_block_refills_and_off_its_fast_path():
    """The step alone, its controller dropped: 100 ticks through 6 refills of a
    16-tick block, then a list, an int time, float32 input and an off-grid time
    (each through the Python slow path), then a bad shape gives its own message."""
    ref = _rt()
    expected = _ticks(ref.step, 0, 100, Q, DQ)
    step = _rt().step
    gc.collect()
    got = _ticks(step, 0, 100, Q, DQ)
    assert all(np.array_equal(a, b) for a, b in zip(got, expected))
    for s in (ref.step, step):
        s(0.1, list(Q), list(DQ))
        s(0.101, Q.astype(np.float32), DQ.astype(np.float32))
        s(0.1025, Q, DQ)  # off the grid
    assert np.array_equal(ref.step(1, Q, DQ), step(1, Q, DQ))  # an int time
    with pytest.raises(ValueError, match=r"q must have shape \(2,\)"):
        step(1.5, np.zeros(3), DQ)
    with pytest.raises(ValueError, match="not later than the last tick"):
        step(0.5, Q, DQ)


def test_a_kept_real_time_step_runs_past_the_default_block_in_a_worker_thread():
    """4096 ticks is the default block: the step kept from a dropped controller runs
    past tick 4096 (the first refill) in a worker thread as in the main one."""
    def run(out):
        step = ft.RealTimeController(ft.AdaptiveFTNSM(), ft.PaperReference(), period=1e-3).step
        gc.collect()
        out.append([np.array(step(k * 1e-3, Q, DQ)) for k in range(4090, 4110)])

    main, worker = [], []
    run(main)
    th = threading.Thread(target=run, args=(worker,))
    th.start()
    th.join()
    assert len(worker) == 1 and all(np.array_equal(a, b) for a, b in zip(main[0], worker[0]))


def test_a_dropped_real_time_controller_is_collected():
    rt = _rt()
    rt.step(0.0, Q, DQ)
    owner = weakref.ref(rt)
    del rt
    gc.collect()
    assert owner() is None


@pytest.mark.parametrize("copier", [copy.copy, copy.deepcopy], ids=["copy", "deepcopy"])
def test_a_copied_real_time_controller_has_its_own_state(copier):
    a = _rt()
    _ticks(a.step, 0, 30, Q, DQ)  # through one refill of the 16-tick block
    b = copier(a)
    assert np.array_equal(b.state, a.state) and b.sigma_norm == a.sigma_norm
    # the copy continues exactly as the original does
    assert all(np.array_equal(x, y) for x, y in zip(_ticks(a.step, 30, 50, Q, DQ), _ticks(b.step, 30, 50, Q, DQ)))
    # resetting the copy leaves the original where it was
    s = a.state
    b.reset()
    assert np.array_equal(a.state, s) and not np.array_equal(b.state, s)
    a.step(0.05, Q, DQ)  # the original's clock was not reset
    with pytest.raises(ValueError, match="not later"):
        a.step(0.01, Q, DQ)
    b.step(0.01, Q, DQ)  # the copy's was


def test_a_real_time_controller_refuses_pickling_with_a_message():
    import pickle

    with pytest.raises(TypeError, match="cannot be pickled"):
        pickle.dumps(_rt())
