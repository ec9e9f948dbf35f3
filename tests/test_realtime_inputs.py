"""RealTimeController.step checks its inputs as simulate does: wrong shapes and kinds are
TypeErrors or ValueErrors naming the argument, the time must increase, and a refused
call leaves the controller's state as it was."""

from __future__ import annotations

import numpy as np
import pytest

import fixedtime as ft
from fixedtime.controllers.factory import make_controller

S = ft.paper_case(1)


@pytest.fixture
def rt():
    return ft.RealTimeController(make_controller("ftnsm", S.model), S.reference, period=1e-3)


@pytest.mark.parametrize("q, err, name", [
    (np.zeros((2, 1)), ValueError, "q"),          # a column, not a vector of the joints
    (np.float64(0.3), ValueError, "q"),           # a scalar is not broadcast to every joint
    (np.zeros(3), ValueError, "q"),
    (None, TypeError, "q"),
    ("0.1,0.2", TypeError, "q"),
])
def test_a_measurement_of_the_wrong_shape_or_kind_names_q(rt, q, err, name):
    state = rt.state
    with pytest.raises(err, match=rf"\b{name}\b"):
        rt.step(0.0, q, np.zeros(2))
    np.testing.assert_array_equal(rt.state, state)


@pytest.mark.parametrize("dq, err", [(None, TypeError), (np.zeros((1, 2)), ValueError), (np.zeros(1), ValueError)])
def test_a_velocity_of_the_wrong_shape_or_kind_names_dq(rt, dq, err):
    with pytest.raises(err, match=r"\bdq\b"):
        rt.step(0.0, S.q0.copy(), dq)


@pytest.mark.parametrize("t", [float("nan"), float("inf"), -float("inf")])
def test_a_time_that_is_not_finite_names_t(rt, t):
    with pytest.raises(ValueError, match=r"\bt\b.*finite|finite.*\bt\b"):
        rt.step(t, S.q0.copy(), np.zeros(2))


def test_time_must_increase_and_a_refused_tick_changes_nothing(rt):
    q, dq = S.q0.copy(), np.zeros(2)
    first = rt.step(0.0, q, dq).copy()
    rt.step(1e-3, q, dq)
    state = rt.state
    for t in (1e-3, 0.5e-3, 0.0):           # the same tick again, an earlier one, the first one
        with pytest.raises(ValueError, match="not later than the last tick"):
            rt.step(t, q, dq)
        np.testing.assert_array_equal(rt.state, state)
    # reset() starts again: the first tick gives the first torque again, bit for bit
    rt.reset()
    np.testing.assert_array_equal(rt.step(0.0, q, dq), first)


def test_lists_and_ints_are_converted_and_give_the_float_arrays_torque(rt):
    a = rt.step(0, [0.5, 0.2], [0.0, 0.0]).copy()
    b = ft.RealTimeController(make_controller("ftnsm", S.model), S.reference, period=1e-3)
    np.testing.assert_array_equal(a, b.step(0.0, np.array([0.5, 0.2]), np.zeros(2)))
