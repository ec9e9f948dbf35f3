"""Plant scaling: scaled() multiplies a plant's own parameters (same meaning on every
plant kind); TwoLinkArm.relative_to sets a true plant relative to the model."""

from __future__ import annotations

import numpy as np
import pytest

import fixedtime as ft


def test_twolink_group_factors_equal_the_named_ones():
    arm = ft.TwoLinkArm.paper_true()
    assert arm.scaled(mass=1.3, inertia=0.5) == arm.scaled(m1=1.3, m2=1.3, J1=0.5, J2=0.5)
    p = arm.scaled(mass=2.0).params
    assert (p.m1, p.m2, p.J1, p.l1) == (2 * arm.params.m1, 2 * arm.params.m2, arm.params.J1, arm.params.l1)
    with pytest.raises(ValueError, match="give mass= or m2=, not both"):
        arm.scaled(mass=2.0, m2=1.0)
    with pytest.raises(ValueError, match="unknown TwoLinkParams field"):
        arm.scaled(mass_scale=2.0)


def test_nlink_scaled_matches_twolink_scaled_for_two_links():
    """The two-link closed form and the n-link arm agree; so must their scaled copies."""
    tl = ft.TwoLinkArm(ft.TwoLinkParams(m1=0.6, m2=1.8, l1=1.0, l2=0.8, J1=0.0, J2=0.0))
    nl = ft.NLinkPlanarArm((0.6, 1.8), (1.0, 0.8), (0.0, 0.0), tl.params.g)
    q, dq = np.array([0.3, -0.7]), np.array([0.2, 0.1])
    np.testing.assert_allclose(tl.mass_matrix(q), nl.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(tl.scaled(mass=1.5).mass_matrix(q), nl.scaled(mass=1.5).mass_matrix(q),
                               rtol=1e-12)
    np.testing.assert_allclose(tl.scaled(mass=1.5).bias(q, dq), nl.scaled(mass=1.5).bias(q, dq), rtol=1e-12)


def test_relative_to_sets_parameters_from_the_model():
    true, model = ft.TwoLinkArm.paper_true(), ft.TwoLinkArm.paper_nominal()
    p = true.relative_to(model, m2=2.0, J1=1.5).params
    assert p.m2 == 2.0 * model.params.m2 and p.J1 == 1.5 * model.params.J1
    assert (p.m1, p.J2, p.l1) == (true.params.m1, true.params.J2, true.params.l1)
    assert true.relative_to(model) == true
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['mass'\]; allowed: m1, m2"):
        true.relative_to(model, mass=2.0)
    with pytest.raises(ValueError, match="factor of m2 must be > 0"):
        true.relative_to(model, m2=-1.0)
    with pytest.raises(TypeError, match="model must be a TwoLinkArm"):
        true.relative_to("nominal", m2=1.0)
