"""PinocchioRobot: URDF robots as plants (the optional 'robots' extra; CI installs it).

The two-link URDF written here is the paper's arm (point masses at the link ends,
rotor inertia as armature, joint axes z, gravity along -y so angles are from the
horizontal): Pinocchio's M, C dq and G must equal the closed form of TwoLinkArm.
A URDF with continuous joints checks their angle state against Pinocchio's (cos, sin)
configuration and against the same URDF with revolute joints.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime import AdaptiveFTNSM, TwoLinkArm, TwoLinkParams, simulate  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.disturbances import PaperDisturbance  # noqa: E402
from fixedtime.plants import PinocchioRobot  # noqa: E402
from fixedtime.disturbances import JointDisturbance  # noqa: E402
from fixedtime.plants.pinocchio import available_robots  # noqa: E402
from fixedtime.plants.tree import TreeDynamics, tree_params  # noqa: E402
from fixedtime.robots import (paper_uncertainty, robot_case, robot_disturbance, robust_gain_scale,  # noqa: E402
                              scaled_gain_settings)

from urdf_fixtures import TWO_LINK_URDF  # noqa: E402


@pytest.fixture(scope="module")
def two_link_urdf(tmp_path_factory):
    p = TwoLinkParams()
    path = tmp_path_factory.mktemp("urdf") / "two_link.urdf"
    path.write_text(TWO_LINK_URDF.format(m1=p.m1, m2=p.m2, l1=p.l1, l2=p.l2))
    return path


@pytest.fixture(scope="module")
def panda():
    return PinocchioRobot("panda")


def _states(n, count, seed, qlo=-np.pi, qhi=np.pi):
    rng = np.random.default_rng(seed)
    return [(rng.uniform(qlo, qhi, n), rng.uniform(-2.0, 2.0, n), rng.uniform(-3.0, 3.0, n))
            for _ in range(count)]


def test_two_link_urdf_equals_the_closed_form(two_link_urdf):
    p = TwoLinkParams()
    arm = TwoLinkArm(p)
    robot = PinocchioRobot(two_link_urdf, gravity=(0.0, -p.g, 0.0), armature=(p.J1, p.J2))
    assert robot.n_dof == 2 and robot.joint_names == ("q1", "q2")
    for q, dq, ddq in _states(2, 50, 1):
        np.testing.assert_allclose(robot.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.coriolis(q, dq) @ dq, arm.coriolis(q, dq) @ dq, rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.gravity(q), arm.gravity(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.bias(q, dq), arm.bias(q, dq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(robot.inverse_dynamics(q, dq, ddq), arm.inverse_dynamics(q, dq, ddq),
                                   rtol=0, atol=1e-12)
        tau = arm.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(robot.forward_dynamics(q, dq, tau), ddq, rtol=0, atol=1e-11)


def test_two_link_urdf_nominal_is_the_paper_nominal(two_link_urdf):
    # the paper's nominal arm is its true arm with masses and J scaled by 5/6
    p = TwoLinkParams()
    robot = PinocchioRobot(two_link_urdf, gravity=(0.0, -p.g, 0.0), armature=(p.J1, p.J2))
    nom = robot.nominal(5.0 / 6.0)
    ref = TwoLinkArm.paper_nominal()
    for q, dq, _ in _states(2, 20, 2):
        np.testing.assert_allclose(nom.mass_matrix(q), ref.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(nom.bias(q, dq), ref.bias(q, dq), rtol=0, atol=1e-12)
    assert nom.mass_scale == pytest.approx(5 / 6) and np.allclose(nom.armature, [5.0, 5.0])
    assert robot.mass_scale == 1.0  # the original is unchanged


def test_two_link_urdf_closed_loop_matches_compiled(two_link_urdf):
    # the whole chain: URDF -> Pinocchio model -> compiled tree loop, against the compiled paper loop
    p = TwoLinkParams()
    robot = PinocchioRobot(two_link_urdf, gravity=(0.0, -p.g, 0.0), armature=(p.J1, p.J2))
    from fixedtime import PaperReference

    kw = dict(q0=[0.5, 0.2], t_final=0.5, disturbance=PaperDisturbance())
    a = simulate(TwoLinkArm.paper_true(), AdaptiveFTNSM(TwoLinkArm.paper_nominal()), PaperReference(), **kw)
    b = simulate(robot, AdaptiveFTNSM(robot.nominal(5.0 / 6.0)), PaperReference(), **kw)
    assert a.ok and b.ok
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.controller_state, a.controller_state, rtol=0, atol=1e-9)


# --- the Panda from example-robot-data: the plant contracts --------------------------

def test_panda_loads_with_fingers_locked(panda):
    assert panda.n_dof == 7
    assert panda.locked_joints == ("panda_finger_joint1", "panda_finger_joint2")
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    lo, hi = panda.position_limits
    assert ((panda.home() >= lo) & (panda.home() <= hi)).all()
    full = PinocchioRobot("panda", locked_joints=[])
    assert full.n_dof == 9


def _panda_states(panda, count, seed):
    lo, hi = panda.position_limits
    rng = np.random.default_rng(seed)
    return [(rng.uniform(lo, hi), rng.uniform(-1.5, 1.5, 7), rng.uniform(-3, 3, 7)) for _ in range(count)]


def test_panda_mass_matrix_spd(panda):
    for q, _, _ in _panda_states(panda, 20, 3):
        M = panda.mass_matrix(q)
        assert np.array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_panda_coriolis_vanishes_at_rest_and_is_linear(panda):
    for q, dq, _ in _panda_states(panda, 10, 4):
        assert np.abs(panda.coriolis(q, np.zeros(7))).max() == 0.0
        np.testing.assert_allclose(panda.coriolis(q, 2.5 * dq), 2.5 * panda.coriolis(q, dq), rtol=1e-12,
                                   atol=1e-12)


def test_panda_dMdt_minus_2C_skew(panda):
    eps = 1e-6
    for q, dq, _ in _panda_states(panda, 10, 5):
        dM = (panda.mass_matrix(q + eps * dq) - panda.mass_matrix(q - eps * dq)) / (2 * eps)
        N = dM - 2 * panda.coriolis(q, dq)
        assert np.abs(N + N.T).max() < 1e-7 * max(1.0, np.abs(dM).max())
        # and C dq + G is the Newton-Euler bias
        np.testing.assert_allclose(panda.coriolis(q, dq) @ dq + panda.gravity(q), panda.bias(q, dq),
                                   rtol=1e-10, atol=1e-10)


def test_panda_forward_inverts_inverse(panda):
    for q, dq, ddq in _panda_states(panda, 10, 6):
        tau = panda.inverse_dynamics(q, dq, ddq)
        np.testing.assert_allclose(tau, panda.mass_matrix(q) @ ddq + panda.bias(q, dq), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(panda.forward_dynamics(q, dq, tau), ddq, rtol=1e-9, atol=1e-9)


def test_panda_gravity_is_the_potential_gradient(panda):
    # G = dV/dq with V = sum m_i g^T c_i, by central differences of the link centres of mass
    model = panda.model
    data = model.createData()

    def potential(q):
        pin.centerOfMass(model, data, q)
        return -panda.total_mass() * float(np.dot(panda.gravity_vector, data.com[0]))

    q = panda.home() + 0.1
    eps = 1e-6
    num = np.array([(potential(q + eps * e) - potential(q - eps * e)) / (2 * eps) for e in np.eye(7)])
    np.testing.assert_allclose(panda.gravity(q), num, rtol=1e-6, atol=1e-7)


def test_armature_adds_to_the_diagonal(panda):
    arm = np.linspace(0.1, 0.7, 7)
    b = PinocchioRobot("panda", armature=arm)
    q, dq, ddq = _panda_states(panda, 1, 7)[0]
    np.testing.assert_allclose(b.mass_matrix(q) - panda.mass_matrix(q), np.diag(arm), atol=1e-12)
    np.testing.assert_allclose(b.inverse_dynamics(q, dq, ddq) - panda.inverse_dynamics(q, dq, ddq), arm * ddq,
                               atol=1e-10)
    np.testing.assert_allclose(b.gravity(q), panda.gravity(q), atol=1e-12)


def test_nominal_scales_masses_and_inertias(panda):
    nom = panda.nominal(0.9)
    assert nom.total_mass() == pytest.approx(0.9 * panda.total_mass(), rel=1e-12)
    q = _panda_states(panda, 1, 8)[0][0]
    # scaling every mass and rotational inertia by s scales M and G by s exactly
    np.testing.assert_allclose(nom.mass_matrix(q), 0.9 * panda.mass_matrix(q), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(nom.gravity(q), 0.9 * panda.gravity(q), rtol=1e-12, atol=1e-12)
    only_mass = panda.nominal(0.9, inertia_scale=1.0)
    assert not np.allclose(only_mass.mass_matrix(q), nom.mass_matrix(q))
    np.testing.assert_allclose(only_mass.gravity(q), nom.gravity(q), rtol=1e-12, atol=1e-12)


def test_gravity_is_set_explicitly(panda):
    up = PinocchioRobot("panda", gravity=(0.0, 0.0, 9.81))
    q = panda.home()
    np.testing.assert_allclose(up.gravity(q), -panda.gravity(q), atol=1e-12)
    zero_g = PinocchioRobot("panda", gravity=(0.0, 0.0, 0.0))
    assert np.abs(zero_g.gravity(q)).max() == 0.0


# --- errors -----------------------------------------------------------------------

def test_unknown_robot_lists_the_available_ones():
    with pytest.raises(ValueError, match="unknown robot 'pandaa'; available: panda, ur3"):
        PinocchioRobot("pandaa")
    assert "panda" in available_robots()


def test_unknown_locked_joint_lists_the_joints():
    with pytest.raises(ValueError, match=r"no joint named \['elbow'\].*available joints: panda_joint1"):
        PinocchioRobot("panda", locked_joints=["elbow"])


def test_bad_urdf_and_missing_file(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ValueError, match="could not be parsed"):
        PinocchioRobot(bad)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        PinocchioRobot(tmp_path / "missing.urdf")


_ONE_JOINT = """<robot name="one"><link name="base"/>
<link name="b"><inertial><origin xyz="{com}"/><mass value="{mass}"/>
<inertia ixx="{ixx}" iyy="{ixx}" izz="{ixx}" ixy="{ixy}" ixz="0" iyz="0"/></inertial></link>
<joint name="j" type="revolute"><parent link="base"/><child link="b"/><axis xyz="{axis}"/>
<limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>"""


@pytest.mark.parametrize("fields,words", [
    (dict(mass="0", ixx="0", ixy="0", axis="0 0 1", com="0 0 0"), ["not positive definite", "['j'] move no mass"]),
    (dict(mass="1", ixx="1", ixy="0", axis="0 0 0", com="0 0 0"), ["not positive definite", "zero joint axis"]),
    (dict(mass="-2", ixx="1", ixy="0", axis="0 0 1", com="0 0 0"), ["negative mass", "-2.0"]),
    (dict(mass="1", ixx="1", ixy="5", axis="0 0 1", com="0 0 0"), ["not symmetric positive semi-definite"]),
])
def test_unphysical_urdf_is_refused_at_load(tmp_path, fields, words):
    """A model no simulation could run is an error naming the joint, not a run that turns
    non-finite at its first step."""
    f = tmp_path / "one.urdf"
    f.write_text(_ONE_JOINT.format(**fields))
    with pytest.raises(ValueError) as e:
        PinocchioRobot(f)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_massless_joint_with_an_armature_loads(tmp_path):
    """Only the rotor moves: M = armature is positive definite, so the model runs."""
    f = tmp_path / "one.urdf"
    f.write_text(_ONE_JOINT.format(mass="0", ixx="0", ixy="0", axis="0 0 1", com="0 0 0"))
    r = PinocchioRobot(f, armature=0.5)
    assert r.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.5, abs=1e-12)


def test_bad_arguments(panda):
    with pytest.raises(ValueError, match="gravity must be 3"):
        PinocchioRobot("panda", gravity=(0.0, -9.81))
    with pytest.raises(ValueError, match="armature must have length 7"):
        PinocchioRobot("panda", armature=(0.1, 0.2))
    with pytest.raises(ValueError, match="mass_scale must be > 0"):
        panda.nominal(0.0)
    with pytest.raises(ValueError, match="q must have shape"):
        panda.mass_matrix(np.zeros(9))


def test_missing_extra_says_what_to_install(monkeypatch):
    import builtins

    from fixedtime.plants import pinocchio as mod

    real = builtins.__import__

    def no_pin(name, *a, **k):
        if name == "pinocchio":
            raise ImportError("No module named 'pinocchio'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pin)
    with pytest.raises(ImportError, match=r"pip install 'fixedtime\[robots\]'"):
        mod.PinocchioRobot("panda")


# --- disturbance and gain scaling carried over from the paper ------------------------

def test_joint_disturbance_is_the_paper_one_for_two_joints():
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(JointDisturbance((1.0, 1.0)).evaluate(t), PaperDisturbance().evaluate(t),
                               rtol=0, atol=1e-15)


def test_robot_disturbance_scales_with_joint_inertia(panda):
    d = robot_disturbance(panda)
    M = panda.mass_matrix(panda.home())
    np.testing.assert_allclose(d.amplitude, np.diag(M) / 12.432, rtol=1e-12)


def test_paper_uncertainty_by_hand():
    # M0(0) and G - G0 at q = 0 of the paper's arm typed in: m1, m2, J = 0.5, 1.5, 5 vs 0.6, 1.8, 6
    M0 = np.array([[5 + 2.0 + 1.5 * 0.64 + 2 * 1.5 * 0.8, 1.5 * 0.64 + 1.5 * 0.8],
                   [1.5 * 0.64 + 1.5 * 0.8, 5 + 1.5 * 0.64]])
    dG = 9.81 * np.array([0.4 * 1.0 + 0.3 * 0.8, 0.3 * 0.8])
    peak = np.array([2.5, 1.5])  # (26): 2 sin t + 0.5 sin(200 pi t), cos 2t + 0.5 sin(200 pi t)
    expect = np.abs(np.linalg.solve(M0, dG)).max() + np.abs(np.linalg.solve(M0, peak)).max()
    assert paper_uncertainty() == pytest.approx(expect, rel=1e-4)


# --- the paper's controller on the Panda under a 10 % mass error ----------------------

@pytest.fixture(scope="module")
def panda_case():
    return robot_case("panda", mass_error=0.1, disturbance_scale=1.0)


def test_ftnsm_tracks_panda_with_scaled_gains(panda_case):
    c = panda_case
    kappa = robust_gain_scale(c.plant, c.model, c.disturbance)
    assert 5.0 < kappa < 8.0  # ~6.5: the Panda's wrist sees ~6x the paper's uncertainty in rad/s^2
    ctrl = make_controller("ftnsm", c.model, scaled_gain_settings("ftnsm", kappa))
    res = simulate(c.plant, ctrl, c.reference, q0=c.q0, dq0=c.dq0, t_final=3.0, disturbance=c.disturbance)
    assert res.ok, res.message
    late = res.t >= 2.0
    err = np.abs(res.error[late]).max(axis=0)
    assert err.max() < 0.05, err  # reference amplitude 0.2 rad
    assert np.abs(res.error[late][:, [0, 1, 2, 4, 6]]).max() < 0.005
    assert np.isfinite(res.tau).all() and np.abs(res.tau).max() < 60.0


def test_ftnsm_panda_paper_gains_bounded(panda_case):
    # the paper's gains unchanged: bounded, but the robust terms are too small for the wrist
    c = panda_case
    ctrl = AdaptiveFTNSM(c.model)
    res = simulate(c.plant, ctrl, c.reference, q0=c.q0, dq0=c.dq0, t_final=2.0, disturbance=c.disturbance)
    assert res.ok, res.message
    err = np.abs(res.error[res.t >= 1.0]).max(axis=0)
    assert err.max() < 0.3
    assert err[[0, 1, 2, 4, 6]].max() < 0.01


def test_cli_robot(capsys):
    from fixedtime.cli import main

    rc = main(["simulate", "--robot", "panda", "--controller", "ctc", "--t-final", "0.2"])
    out = capsys.readouterr().out
    assert rc == 0 and "panda (7 joints, mass error 0.1)" in out and "status=ok" in out
    rc = main(["simulate", "--robot", "nosuchrobot", "--t-final", "0.2"])
    assert rc != 0
    assert "available: panda" in capsys.readouterr().err


# ---- continuous joints -------------------------------------------------------------
# Pinocchio gives a continuous (unbounded revolute) joint a (cos, sin) pair of
# coordinates for one velocity; PinocchioRobot and the compiled tree take its angle.
# The references are independent of the conversion under test: Pinocchio's own crba /
# rnea at the (cos, sin) configuration written out here by hand, and the same URDF with
# every continuous joint declared revolute (whose coordinate is the angle in Pinocchio too).

# a spatial chain with two continuous joints (one on a tilted axis), a revolute and a
# prismatic joint, and a branch
CONTINUOUS_URDF = """<?xml version="1.0"?>
<robot name="continuous">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.05 0.02 0.2" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0.002" iyy="0.04" iyz="0.003" izz="0.03"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.2 0.0 0.05"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.015"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.0 0.05 0.1" rpy="0.3 0 0.2"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="d"><inertial><origin xyz="0.0 0.0 0.08"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <link name="e"><inertial><origin xyz="0.1 0.0 0.0"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="yaw" type="{yaw}"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/><axis xyz="0 0 1"/>{limit}</joint>
  <joint name="shoulder" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.3" rpy="0.2 -0.1 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="40" velocity="5"/></joint>
  <joint name="roll" type="{roll}"><parent link="b"/><child link="c"/>
    <origin xyz="0.3 0 0"/><axis xyz="0.48 0.6 0.64"/>{limit}</joint>
  <joint name="slide" type="prismatic"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.15"/><axis xyz="0 0 1"/><limit lower="-0.1" upper="0.1" effort="50" velocity="1"/></joint>
  <joint name="side" type="revolute"><parent link="a"/><child link="e"/>
    <origin xyz="0 0.1 0.2"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="5"/></joint>
</robot>
"""
_CONT = dict(yaw="continuous", roll="continuous", limit='<limit effort="30" velocity="5"/>')
_REV = dict(yaw="revolute", roll="revolute", limit='<limit lower="-100" upper="100" effort="30" velocity="5"/>')


@pytest.fixture(scope="module")
def urdfs(tmp_path_factory):
    d = tmp_path_factory.mktemp("urdf")
    (d / "continuous.urdf").write_text(CONTINUOUS_URDF.format(**_CONT))
    (d / "revolute.urdf").write_text(CONTINUOUS_URDF.format(**_REV))
    return d / "continuous.urdf", d / "revolute.urdf"


@pytest.fixture(scope="module")
def robots(urdfs):
    arm = (0.1, 0.0, 0.05, 0.0, 0.02)
    return PinocchioRobot(urdfs[0], armature=arm), PinocchioRobot(urdfs[1], armature=arm)


def _angle_states(n, count, seed):
    rng = np.random.default_rng(seed)
    # angles beyond +-pi too: a continuous joint has no range
    return [(rng.uniform(-2 * np.pi, 2 * np.pi, n), rng.uniform(-3.0, 3.0, n), rng.uniform(-5.0, 5.0, n))
            for _ in range(count)]


def _pin_config(model, q):
    """Pinocchio's q of the angles q, written out from the model's joints."""
    out = np.empty(model.nq)
    for i in range(1, model.njoints):
        jm = model.joints[i]
        x = q[jm.idx_v]
        if jm.nq == 2:
            out[jm.idx_q], out[jm.idx_q + 1] = math.cos(x), math.sin(x)
        else:
            out[jm.idx_q] = x
    return out


def _pin_mass(model, data, qp):
    M = np.array(pin.crba(model, data, qp))
    return np.triu(M) + np.triu(M, 1).T


def test_the_robot_has_its_continuous_joints_as_angles(robots):
    cont, rev = robots
    m = cont.model
    assert m.nq == 7 and m.nv == 5 and cont.n_dof == 5
    assert cont.continuous_joints == ("yaw", "roll") and rev.continuous_joints == ()
    assert cont.joint_names == rev.joint_names
    lo, hi = cont.position_limits
    assert lo.shape == hi.shape == (5,)
    assert np.isneginf(lo[[0, 2]]).all() and np.isposinf(hi[[0, 2]]).all()
    np.testing.assert_array_equal(lo[[1, 3, 4]], [-2.0, -0.1, -1.0])
    np.testing.assert_array_equal(hi[[1, 3, 4]], [2.0, 0.1, 1.0])
    np.testing.assert_array_equal(cont.effort_limits, [30.0, 40.0, 30.0, 50.0, 10.0])
    np.testing.assert_array_equal(cont.home(), np.zeros(5))
    q = np.array([0.3, -0.2, 4.0, 0.05, 0.1])
    np.testing.assert_array_equal(cont.configuration(q), _pin_config(m, q))
    np.testing.assert_array_equal(rev.configuration(q), q)  # no continuous joint: q itself
    with pytest.raises(ValueError, match="shape"):
        cont.configuration(np.zeros(7))  # Pinocchio's own configuration is not the state


def test_tree_params_pack_continuous_joints_as_revolute(robots):
    cont, rev = robots
    pc, pr = cont.tree_params(), rev.tree_params()
    assert pc.shape == pr.shape == (4 + 28 * 5,)
    # the same tree: only the joints' limits differ, and the tree has none
    np.testing.assert_array_equal(pc, pr)
    np.testing.assert_array_equal(tree_params(cont.model), pc)


def test_tree_dynamics_equal_pinocchio_at_the_cos_sin_configuration(robots):
    cont, _ = robots
    model = cont.model
    data = model.createData()
    tree = TreeDynamics(cont.tree_params())
    for q, dq, tau in _angle_states(5, 300, 7):
        qp = _pin_config(model, q)
        M = _pin_mass(model, data, qp)
        b = np.array(pin.rnea(model, data, qp, dq, np.zeros(5)))
        scale = np.abs(M).max()
        np.testing.assert_allclose(tree.mass_matrix(q), M, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(tree.bias(q, dq), b, rtol=0, atol=1e-12 * max(1.0, np.abs(b).max()))
        np.testing.assert_allclose(tree.forward_dynamics(q, dq, tau), np.array(pin.aba(model, data, qp, dq, tau)),
                                   rtol=1e-9, atol=1e-9)
        C = np.array(pin.computeCoriolisMatrix(model, data, qp, dq))
        np.testing.assert_allclose(tree.coriolis_matrix(q, dq), C, rtol=0, atol=1e-11 * max(1.0, np.abs(C).max()))


def test_robot_dynamics_equal_the_revolute_twin(robots):
    # the continuous joints at angle x are the revolute ones at x: M, C, G, bias, ABA
    cont, rev = robots
    for q, dq, tau in _angle_states(5, 100, 11):
        np.testing.assert_allclose(cont.mass_matrix(q), rev.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(cont.coriolis(q, dq), rev.coriolis(q, dq), rtol=0, atol=1e-11)
        np.testing.assert_allclose(cont.gravity(q), rev.gravity(q), rtol=0, atol=1e-11)
        np.testing.assert_allclose(cont.bias(q, dq), rev.bias(q, dq), rtol=0, atol=1e-11)
        np.testing.assert_allclose(cont.inverse_dynamics(q, dq, tau), rev.inverse_dynamics(q, dq, tau),
                                   rtol=0, atol=1e-10)
        np.testing.assert_allclose(cont.forward_dynamics(q, dq, tau), rev.forward_dynamics(q, dq, tau),
                                   rtol=1e-9, atol=1e-9)
    # and the robot's dynamics are periodic in a continuous joint's angle
    q = np.array([0.4, 0.3, -1.0, 0.02, 0.5])
    np.testing.assert_allclose(cont.mass_matrix(q + [2 * np.pi, 0, -4 * np.pi, 0, 0]), cont.mass_matrix(q),
                               rtol=0, atol=1e-12)


def test_a_continuous_joint_can_be_locked_at_an_angle(urdfs):
    full = PinocchioRobot(urdfs[0])
    locked = PinocchioRobot(urdfs[0], locked_joints=["roll"], locked_positions={"roll": 0.7})
    assert locked.n_dof == 4 and locked.continuous_joints == ("yaw",)
    keep = [0, 1, 3, 4]
    for q, dq, _ in _angle_states(4, 20, 3):
        qf = np.insert(q, 2, 0.7)
        dqf = np.insert(dq, 2, 0.0)
        np.testing.assert_allclose(locked.mass_matrix(q), full.mass_matrix(qf)[np.ix_(keep, keep)], rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(locked.bias(q, dq), full.bias(qf, dqf)[keep], rtol=0, atol=1e-11)


def test_floating_and_planar_joints_are_still_refused(tmp_path):
    for kind in ("floating", "planar"):
        path = tmp_path / f"{kind}.urdf"
        path.write_text(CONTINUOUS_URDF.format(**_CONT).replace('name="roll" type="continuous"',
                                                                f'name="roll" type="{kind}"'))
        with pytest.raises(ValueError, match=r"roll .*(revolute, prismatic or continuous)"):
            PinocchioRobot(path)
        locked = PinocchioRobot(path, locked_joints=["roll"])  # locked, it is fine
        assert locked.n_dof == 4


def _kinova():
    try:
        return PinocchioRobot("kinova", armature=0.05)
    except (ImportError, FileNotFoundError) as exc:  # example-robot-data missing or too old
        pytest.skip(f"no Kinova model: {exc}")


def test_the_kinova_runs_with_all_six_joints():
    robot = _kinova()
    model = robot.model
    data = model.createData()
    assert robot.n_dof == 6 and model.nq == 9
    assert len(robot.continuous_joints) == 3
    tree = TreeDynamics(robot.tree_params())
    for q, dq, _ in _angle_states(6, 200, 5):
        qp = _pin_config(model, q)
        M = _pin_mass(model, data, qp)
        b = np.array(pin.rnea(model, data, qp, dq, np.zeros(6)))
        np.testing.assert_allclose(tree.mass_matrix(q), M, rtol=0, atol=1e-12 * np.abs(M).max())
        np.testing.assert_allclose(tree.bias(q, dq), b, rtol=0, atol=1e-11 * max(1.0, np.abs(b).max()))
        np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=0, atol=0)
