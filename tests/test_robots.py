"""fixedtime.robots: the paper's disturbance and gains carried over to other plants
(no Pinocchio needed for these; tests/plants/test_pinocchio.py covers the URDF robots)."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

import fixedtime as ft
from fixedtime import robots


def test_paper_m11_by_hand():
    p = ft.TwoLinkArm.paper_true().params
    by_hand = p.J1 + (p.m1 + p.m2) * p.l1 ** 2 + p.m2 * p.l2 ** 2 + 2 * p.m2 * p.l1 * p.l2
    assert robots.PAPER_M11 == pytest.approx(by_hand, rel=1e-12)


def test_robot_disturbance_on_the_paper_arm_is_26_at_joint_one():
    arm = ft.TwoLinkArm.paper_true()
    d = robots.robot_disturbance(arm, q=np.zeros(2))
    p = arm.params
    m22 = p.J2 + p.m2 * p.l2 ** 2  # M22 of the closed form at q = 0
    np.testing.assert_allclose(d.amplitude, [1.0, m22 / robots.PAPER_M11], rtol=1e-12)
    t = np.linspace(0.0, 3.0, 301)
    np.testing.assert_allclose(d.evaluate(t)[:, 0], ft.PaperDisturbance().evaluate(t)[:, 0], atol=1e-12)
    assert robots.robot_disturbance(arm, scale=0.0, q=np.zeros(2)).amplitude == (0.0, 0.0)
    with pytest.raises(ValueError, match="scale must be >= 0"):
        robots.robot_disturbance(arm, scale=-1.0, q=np.zeros(2))


def test_gain_scale_of_the_paper_itself_is_one_and_gives_the_paper_gains():
    s = ft.paper_case(1)
    kappa = robots.robust_gain_scale(s.plant, s.model, s.disturbance, q=np.zeros(2))
    assert kappa == pytest.approx(1.0, abs=1e-12)
    defaults = {f.name: f.default for f in fields(ft.FTNSMGains)}
    for k, v in robots.scaled_gain_settings("ftnsm", 1.0).items():
        assert v == pytest.approx(np.asarray(defaults[k]).ravel()[0]), k
    assert robots.scaled_gain_settings("anftsmc", 2.0)["xi"] == pytest.approx(
        2.0 * np.asarray({f.name: f.default for f in fields(ft.ANFTSMCGains)}["xi"]).ravel()[0])
    assert robots.scaled_gain_settings("ctc", 3.0) == {}
    with pytest.raises(ValueError, match="controller must be one of"):
        robots.scaled_gain_settings("pid", 1.0)


def test_a_larger_model_error_needs_larger_gains():
    true = ft.TwoLinkArm.paper_true()
    small = robots.acceleration_uncertainty(true, true.scaled(mass=0.9), np.zeros(2))
    large = robots.acceleration_uncertainty(true, true.scaled(mass=0.5), np.zeros(2))
    assert 0.0 < small < large
    # no model error, no disturbance: nothing to dominate
    assert robots.acceleration_uncertainty(true, true, np.zeros(2)) == pytest.approx(0.0, abs=1e-12)


def test_the_robot_defaults_are_declared_once():
    """robot_case's keywords, the --robot flags of simulate and explore (and the refusal of
    robot-only flags without --robot), the explorer's robot spec and its disturbance scale
    all take their defaults from robots.ROBOT_DEFAULTS; the explorer reads none of them
    from a command."""
    import ast
    import inspect
    from pathlib import Path

    from fixedtime import cli
    from fixedtime.commands import _run_options
    from fixedtime.explore import config

    D = robots.ROBOT_DEFAULTS
    assert isinstance(D, robots.RobotCaseDefaults)
    assert (D.mass_error, D.amplitude, D.omega, D.disturbance_scale, D.locked_joints) == (0.1, 0.2, 1.0, 1.0, None)
    with pytest.raises(AttributeError):
        D.disturbance_scale = 0.0  # frozen: one value for everyone
    sig = inspect.signature(robots.robot_case).parameters
    for f in fields(D):
        assert sig[f.name].default == getattr(D, f.name), f.name
    flag_dest = {"mass_error": "mass_error", "amplitude": "amplitude", "omega": "omega",
                 "disturbance_scale": "disturbance", "locked_joints": "lock"}
    assert set(flag_dest) == {f.name for f in fields(D)}
    for command in ("simulate", "explore"):
        args = cli.build_parser().parse_args([command, "--robot", "panda"])
        for name, dest in flag_dest.items():
            assert getattr(args, dest) == getattr(D, name), (command, dest)
            assert _run_options.ROBOT_ONLY_FLAGS[dest][1] == getattr(D, name), dest
    spec = config.RobotSpec("panda")
    assert (spec.mass_error, spec.amplitude, spec.omega, spec.lock) == (D.mass_error, D.amplitude, D.omega,
                                                                       D.locked_joints)
    assert config.ExploreConfig().disturbance_scale == D.disturbance_scale
    assert inspect.signature(config.robot_setup).parameters["disturbance_scale"].default == D.disturbance_scale
    explore_dir = Path(config.__file__).parent
    for path in sorted(explore_dir.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                target = (node.module or "") if node.level == 0 else "." * node.level + (node.module or "")
                assert not target.startswith(("fixedtime.commands", "..commands")), f"explore/{path.name}: {target}"
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("fixedtime.commands") for a in node.names), path.name
