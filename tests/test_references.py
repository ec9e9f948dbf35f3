"""References for any robot: analytic derivatives against finite differences and
closed forms typed in here."""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime import ConstantReference, PaperReference, QuinticReference, SinusoidReference


def central(ref, t, which, h=1e-5):
    """Central difference of output ``which`` (0: q_d, 1: dq_d) of ``ref`` at times t."""
    return (ref.evaluate(t + h)[which] - ref.evaluate(t - h)[which]) / (2 * h)


REFS = [
    pytest.param(PaperReference(), id="paper"),
    pytest.param(SinusoidReference(offset=(0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785),
                                   amplitude=(0.2, 0.1, 0.3, 0.2, 0.1, 0.05, 0.4),
                                   omega=(1.0, 0.5, 2.0, 0.7, 3.0, 1.3, 0.9), phase=(0, 1, 2, 3, 4, 5, 6)),
                 id="sinusoid7"),
    pytest.param(QuinticReference(q_start=(0.0, 0.5, -1.0), q_end=(1.0, -0.5, 0.2), duration=1.5, t_start=0.3),
                 id="quintic3"),
]


@pytest.mark.parametrize("ref", REFS)
def test_derivatives_match_finite_differences(ref):
    # inside the motion (the quintic is only C2 at its ends, so stay off them)
    t = np.linspace(0.35, 1.75, 57)
    q, dq, ddq = ref.evaluate(t)
    assert q.shape == dq.shape == ddq.shape == (t.size, ref.n_dof)
    np.testing.assert_allclose(dq, central(ref, t, 0), rtol=0, atol=1e-8)
    np.testing.assert_allclose(ddq, central(ref, t, 1), rtol=0, atol=1e-7)


def test_sinusoid_closed_form_and_broadcast():
    ref = SinusoidReference(offset=(0.1, 0.2, 0.3), amplitude=0.5, omega=2.0, phase=0.25)
    t = 0.8
    q, dq, ddq = ref(t)
    np.testing.assert_allclose(q, np.array([0.1, 0.2, 0.3]) + 0.5 * np.sin(1.6 + 0.25), atol=1e-15)
    np.testing.assert_allclose(dq, np.full(3, 1.0 * np.cos(1.85)), atol=1e-15)
    np.testing.assert_allclose(ddq, np.full(3, -2.0 * np.sin(1.85)), atol=1e-15)
    assert ref.n_dof == 3 and ref.amplitude == (0.5, 0.5, 0.5)


def test_sinusoid_starts_at_home_with_velocity():
    home = (0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785)
    q, dq, ddq = SinusoidReference(offset=home, amplitude=0.2, omega=1.0)(0.0)
    np.testing.assert_array_equal(q, home)
    np.testing.assert_allclose(dq, 0.2)
    np.testing.assert_allclose(ddq, 0.0, atol=0)


def test_quintic_boundary_conditions_and_hold():
    a, b = np.array([0.0, 0.5]), np.array([1.0, -0.5])
    ref = QuinticReference(q_start=a, q_end=b, duration=2.0, t_start=1.0)
    for t, qexp in ((0.0, a), (1.0, a), (3.0, b), (5.0, b)):
        q, dq, ddq = ref(t)
        np.testing.assert_allclose(q, qexp, atol=1e-15)
        np.testing.assert_array_equal(dq, 0.0)
        np.testing.assert_array_equal(ddq, 0.0)
    # midpoint: s(1/2) = 1/2, s'(1/2) = 30/16 / T, s''(1/2) = 0
    q, dq, ddq = ref(2.0)
    np.testing.assert_allclose(q, (a + b) / 2, atol=1e-15)
    np.testing.assert_allclose(dq, (b - a) * 30 / 16 / 2.0, atol=1e-15)
    np.testing.assert_allclose(ddq, 0.0, atol=1e-14)
    # the displacement integrates the velocity (Simpson on a fine grid)
    t = np.linspace(1.0, 3.0, 2001)
    v = ref.evaluate(t)[1]
    w = np.ones(t.size)
    w[1:-1:2], w[2:-1:2] = 4, 2
    np.testing.assert_allclose((t[1] - t[0]) / 3 * (w[:, None] * v).sum(0), b - a, atol=1e-12)


def test_quintic_peak_velocity_and_acceleration():
    # peak of s' is 15/8 at x = 1/2; peak of |s''| is 10/sqrt(3) at x = 1/2 -+ sqrt(3)/6
    ref = QuinticReference(q_start=(0.0,), q_end=(1.0,), duration=1.0)
    t = np.linspace(0, 1, 200001)
    _, dq, ddq = ref.evaluate(t)
    assert dq.max() == pytest.approx(15 / 8, rel=1e-9)
    assert np.abs(ddq).max() == pytest.approx(10 / np.sqrt(3), rel=1e-8)


def test_constant_reference():
    q, dq, ddq = ConstantReference((0.3, -0.2))(4.0)
    np.testing.assert_array_equal(q, [0.3, -0.2])
    assert not dq.any() and not ddq.any()


@pytest.mark.parametrize("make, pattern", [
    (lambda: SinusoidReference(offset=(0.0, 0.0), amplitude=(0.1, 0.2, 0.3)), "amplitude must have length 2"),
    (lambda: SinusoidReference(offset=(0.0, np.nan)), "offset must be finite"),
    (lambda: SinusoidReference(offset=(0.0,), omega="fast"), "omega must be"),
    (lambda: QuinticReference(q_start=(0.0, 0.0), q_end=(1.0,)), "q_end must have length 2"),
    (lambda: QuinticReference(q_start=(0.0,), q_end=(1.0,), duration=0.0), "duration must be > 0"),
    (lambda: QuinticReference(q_start=(0.0,), q_end=(1.0,), t_start=np.inf), "t_start must be finite"),
])
def test_reference_validation(make, pattern):
    with pytest.raises((ValueError, TypeError), match=pattern):
        make()


def test_quintic_peaks_are_the_closed_form_and_overflow_is_refused():
    """Peak velocity 15/8 d/T at mid-move and peak acceleration 10/sqrt(3) d/T^2 at
    x = (3 - sqrt(3))/6 (closed forms of the quintic), checked on a fine grid; a move whose
    peaks overflow is refused when built (a duration of 1e300 used to raise OverflowError
    from T**2 in evaluate, a duration of 1e-300 gave an infinite acceleration)."""
    from fixedtime import QuinticReference

    r = QuinticReference(q_start=[0.0], q_end=[2.0], duration=4.0)
    t = np.linspace(0.0, 4.0, 400_001)
    _, dq, ddq = r.evaluate(t)
    assert np.abs(dq).max() == pytest.approx(15 / 8 * 2.0 / 4.0, rel=1e-9)
    assert np.abs(ddq).max() == pytest.approx(10 / np.sqrt(3) * 2.0 / 16.0, rel=1e-8)
    for kw in (dict(duration=1e-300), dict(q_end=[1e308], q_start=[-1e308]), dict(q_end=[1e308])):
        args = dict(q_start=[0.0], q_end=[1.0], duration=1.0)
        args.update(kw)
        with pytest.raises(ValueError, match="non-finite step, peak velocity or peak acceleration"):
            QuinticReference(**args)
    long = QuinticReference(q_start=[0.0], q_end=[1.0], duration=1e300)
    assert all(np.isfinite(a).all() for a in long.evaluate(np.linspace(0.0, 1.0, 5)))


def test_sinusoid_whose_acceleration_overflows_is_refused():
    from fixedtime import SinusoidReference

    with pytest.raises(ValueError, match=r"amplitude x omega\^2 .* overflows at joint 2: amplitude 0.2 rad, omega 1e\+308"):
        SinusoidReference(offset=(0.0, 0.0), amplitude=0.2, omega=(1.0, 1e308))
    ok = SinusoidReference(offset=(0.0,), amplitude=1.0, omega=1e150)
    assert np.isfinite(ok.evaluate(np.array([0.3]))[2]).all()
