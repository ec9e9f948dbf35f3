"""The compiled kinematic-tree plant family against Pinocchio and the closed form.

Pinocchio is the independent reference: at random states the compiled CRBA mass
matrix, the RNEA bias C dq + G (and its parts) and the Cholesky forward dynamics
must equal pin.crba, pin.rnea, pin.computeGeneralizedGravity and pin.aba. The
paper's two-link arm written as a URDF must equal TwoLinkArm's closed form, and
the compiled closed loop of a robot must equal the Python-object loop, which
runs the same robot through Pinocchio.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime import PaperReference, TwoLinkArm, TwoLinkParams, simulate  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.disturbances import PaperDisturbance  # noqa: E402
from fixedtime.plants import PinocchioRobot  # noqa: E402
from fixedtime.plants._compiled import PLANT_TREE  # noqa: E402
from fixedtime.robots import robot_case  # noqa: E402
from fixedtime.plants.tree import TreeDynamics  # noqa: E402

from urdf_fixtures import TWO_LINK_URDF  # noqa: E402

# a branching tree with a prismatic joint and tilted axes: what the arms do not exercise
BRANCHED_URDF = """<?xml version="1.0"?>
<robot name="branched">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0.02 0.3" rpy="0.1 0.2 0.3"/><mass value="2.0"/>
    <inertia ixx="0.05" ixy="0.001" ixz="0.002" iyy="0.04" iyz="0.003" izz="0.03"/></inertial></link>
  <link name="b"><inertial><origin xyz="0.0 0.2 0.05"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.015"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.05 0.0 0.1" rpy="0.3 0 0.2"/><mass value="0.7"/>
    <inertia ixx="0.004" ixy="0.0002" ixz="0" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="d"><inertial><origin xyz="0.0 0.0 0.08"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.4"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0.2 0 0.3" rpy="0.2 -0.1 0"/><axis xyz="0.6 0 0.8"/><limit lower="-1" upper="1" effort="50" velocity="5"/></joint>
  <joint name="j3" type="revolute"><parent link="a"/><child link="c"/>
    <origin xyz="-0.1 0.1 0.3" rpy="0 0.5 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <joint name="j4" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.2"/><axis xyz="0.48 0.6 0.64"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
</robot>
"""


def _robot(spec, tmp_path_factory):
    if spec == "branched":
        path = tmp_path_factory.mktemp("urdf") / "branched.urdf"
        path.write_text(BRANCHED_URDF)
        return PinocchioRobot(path, armature=(0.1, 0.2, 0.0, 0.05))
    return PinocchioRobot(spec, armature=0.1)


def _max_rel(a, b):
    """Largest deviation, relative to the reference's largest entry (at least 1)."""
    return float(np.abs(a - b).max() / max(1.0, np.abs(b).max()))


@pytest.mark.parametrize("spec", ["panda", "ur5", "branched"])
def test_tree_equals_pinocchio_at_1000_states(spec, tmp_path_factory):
    robot = _robot(spec, tmp_path_factory)
    model = robot.model
    data = model.createData()
    T = TreeDynamics(robot.tree_params())
    n = robot.n_dof
    rng = np.random.default_rng(12)
    worst = dict(M=0.0, Cdq=0.0, G=0.0, qdd=0.0)
    for _ in range(1000):
        q = rng.uniform(-np.pi, np.pi, n)
        dq = rng.uniform(-3.0, 3.0, n)
        tau = rng.uniform(-30.0, 30.0, n)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        Cdq = pin.rnea(model, data, q, dq, np.zeros(n)) - G
        qdd = pin.aba(model, data, q, dq, tau)
        G_t = T.gravity(q)
        worst["M"] = max(worst["M"], _max_rel(T.mass_matrix(q), M))
        worst["G"] = max(worst["G"], _max_rel(G_t, G))
        worst["Cdq"] = max(worst["Cdq"], _max_rel(T.bias(q, dq) - G_t, Cdq))
        worst["qdd"] = max(worst["qdd"], _max_rel(T.forward_dynamics(q, dq, tau), qdd))
    assert max(worst.values()) < 1e-12, worst


def test_tree_params_layout_and_scaling():
    robot = PinocchioRobot("panda")
    p = robot.tree_params()
    code, p2 = robot.kernel_spec()
    assert code == PLANT_TREE and np.array_equal(p, p2) and p[0] == 7
    np.testing.assert_array_equal(p[1:4], [0.0, 0.0, -9.81])
    # a chain: joint i hangs from joint i - 1; all revolute
    assert [p[4 + 28 * i] for i in range(7)] == [-1, 0, 1, 2, 3, 4, 5]
    assert all(p[5 + 28 * i] == 0.0 for i in range(7))
    # the nominal model is the same family with scaled masses: M scales with the mass factor
    nom = robot.nominal(0.8, inertia_scale=0.8, armature_scale=0.8)
    q = robot.home()
    np.testing.assert_allclose(TreeDynamics(nom.tree_params()).mass_matrix(q),
                               0.8 * TreeDynamics(p).mass_matrix(q), rtol=1e-13, atol=1e-15)
    with pytest.raises(ValueError, match="params"):
        TreeDynamics(p[:-1])


def _two_link_robot(tmp_path_factory, p):
    path = tmp_path_factory.mktemp("urdf") / "two_link.urdf"
    path.write_text(TWO_LINK_URDF.format(m1=p.m1, m2=p.m2, l1=p.l1, l2=p.l2))
    return PinocchioRobot(path, gravity=(0.0, -p.g, 0.0), armature=(p.J1, p.J2))


def test_two_link_urdf_tree_equals_twolinkarm(tmp_path_factory):
    p = TwoLinkParams()
    arm = TwoLinkArm(p)
    T = TreeDynamics(_two_link_robot(tmp_path_factory, p).tree_params())
    rng = np.random.default_rng(3)
    for _ in range(1000):
        q = rng.uniform(-np.pi, np.pi, 2)
        dq = rng.uniform(-3.0, 3.0, 2)
        tau = rng.uniform(-50.0, 50.0, 2)
        np.testing.assert_allclose(T.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(T.gravity(q), arm.gravity(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(T.bias(q, dq), arm.bias(q, dq), rtol=0, atol=1e-12)
        np.testing.assert_allclose(T.forward_dynamics(q, dq, tau), arm.forward_dynamics(q, dq, tau),
                                   rtol=0, atol=1e-12)


@pytest.mark.parametrize("ctrl", ["ftnsm", "ctc"])
def test_two_link_urdf_compiled_tree_loop_equals_paper_loop(ctrl, tmp_path_factory):
    p = TwoLinkParams()
    robot = _two_link_robot(tmp_path_factory, p)
    kw = dict(q0=[0.5, 0.2], t_final=2.0, disturbance=PaperDisturbance())
    a = simulate(TwoLinkArm.paper_true(), make_controller(ctrl, TwoLinkArm.paper_nominal()),
                 PaperReference(), **kw)
    b = simulate(robot, make_controller(ctrl, robot.nominal(5.0 / 6.0)), PaperReference(), **kw)
    assert a.ok and b.ok
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-8)


@pytest.fixture(scope="module")
def panda_case():
    return robot_case("panda", mass_error=0.1, disturbance_scale=1.0)


@pytest.mark.parametrize("hold", ["stage", "zoh"])
@pytest.mark.parametrize("ctrl", ["ftnsm", "anftsmc", "ctc"])
def test_panda_compiled_loop_equals_python_loop(panda_case, ctrl, hold):
    from fixedtime._pyloop import simulate_python
    from fixedtime.simulate import prepare

    c = panda_case
    controller = make_controller(ctrl, c.model)
    kw = dict(t_final=2.0, disturbance=c.disturbance, hold=hold)
    a = simulate(c.plant, controller, c.reference, q0=c.q0, dq0=c.dq0, **kw)
    setup = prepare(c.plant, controller, c.reference, **kw)
    b = simulate_python(c.plant, controller, setup, np.asarray(c.q0, float), np.asarray(c.dq0, float),
                        controller.initial_state())
    assert a.status == b.status
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.dq, b.dq, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.controller_state, b.controller_state, rtol=0, atol=1e-9)


def test_panda_realtime_tick_equals_compiled_zoh(panda_case):
    from fixedtime import RealTimeController

    c = panda_case
    controller = make_controller("ftnsm", c.model)
    dt = 1e-3
    res = simulate(c.plant, controller, c.reference, q0=c.q0, dq0=c.dq0, t_final=0.2, dt=dt, hold="zoh")
    rt = RealTimeController(controller, c.reference, dt)
    for k in range(res.t.size - 1):
        tau = rt.step(res.t[k], res.q[k], res.dq[k])
        np.testing.assert_allclose(tau, res.tau[k], rtol=0, atol=1e-9)


# ---- the plant reusing its model's evaluation (family PLANT_TREE_SHARED) ---------------------
def test_scaled_copy_factor_finds_k_only_for_a_scaled_copy():
    from fixedtime.plants._compiled import PLANT_TREE_SHARED
    from fixedtime.plants.tree import scaled_copy_factor, share_tree_model

    robot = PinocchioRobot("panda")
    p = robot.tree_params()
    assert scaled_copy_factor(p, p) == 1.0
    assert scaled_copy_factor(p, robot.nominal(0.9).tree_params()) == pytest.approx(0.9, rel=1e-14)
    # masses and inertias scaled differently, the armature alone scaled, the geometry or gravity changed
    assert scaled_copy_factor(p, robot.nominal(0.9, inertia_scale=0.8).tree_params()) is None
    assert scaled_copy_factor(p, PinocchioRobot("panda", armature=0.1).tree_params()) is None
    moved = p.copy()
    moved[4 + 28 * 3 + 12] += 1e-9          # a placement translation of joint 4
    assert scaled_copy_factor(p, moved) is None
    assert scaled_copy_factor(p, PinocchioRobot("panda", gravity=(0, 0, -9.8)).tree_params()) is None
    assert scaled_copy_factor(p, p[:-28]) is None
    code, pp, mcode = share_tree_model(PLANT_TREE, p, PLANT_TREE, robot.nominal(0.9).tree_params())
    assert code == mcode == PLANT_TREE_SHARED and pp.size == p.size + 1
    assert np.array_equal(pp[:-1], p) and pp[-1] == pytest.approx(0.9, rel=1e-14)
    other = robot.nominal(0.9, inertia_scale=0.8).tree_params()
    code, pp, mcode = share_tree_model(PLANT_TREE, p, PLANT_TREE, other)
    assert code == mcode == PLANT_TREE and pp is not None and pp.size == p.size


def test_the_memo_serves_only_the_state_it_was_made_at():
    """Family PLANT_TREE_SHARED: the model's evaluation (bias) leaves a memo in the shared
    scratch; the plant's acceleration takes M0 / k, b0 / k from it at exactly that state,
    and evaluates the tree itself at any other (compared with the plain tree family)."""
    from fixedtime import _engine
    from fixedtime.plants._compiled import PLANT_TREE, PLANT_TREE_SHARED

    robot = PinocchioRobot("panda")
    p = robot.tree_params()
    k = 0.9
    pk = np.append(p, k)
    n = 7
    w = np.zeros(_engine.plant_work_size(PLANT_TREE_SHARED, n))
    rng = np.random.default_rng(5)
    q, dq, tau, d = (rng.uniform(-1, 1, n) for _ in range(4))
    M0, b0, acc, plain = np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n)
    assert _engine.plant_accel(PLANT_TREE, p, q, dq, tau, d, plain, np.zeros(_engine.plant_work_size(PLANT_TREE, n)))
    # an empty memo: the shared plant evaluates its own tree, the plain tree's answer exactly
    assert _engine.plant_accel(PLANT_TREE_SHARED, pk, q, dq, tau, d, acc, w)
    np.testing.assert_array_equal(acc, plain)
    # the model of the scaled copy (masses and inertias x k) evaluated at (q, dq): the memo
    model = robot.nominal(k).tree_params()
    _engine.model_bias(PLANT_TREE_SHARED, model, q, dq, M0, b0, w)
    assert _engine.plant_accel(PLANT_TREE_SHARED, pk, q, dq, tau, d, acc, w)
    expected = np.linalg.solve(M0 / k, tau + d - b0 / k)
    np.testing.assert_allclose(acc, expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(acc, plain, rtol=1e-9, atol=1e-9)   # the same plant, to round-off
    # one ulp off in q, or in dq: no memo, the plant's own evaluation (bit for bit the plain one)
    for vec in (q, dq):
        moved = vec.copy()
        moved[3] = np.nextafter(moved[3], 2.0)
        args = (moved, dq) if vec is q else (q, moved)
        ref = np.empty(n)
        _engine.plant_accel(PLANT_TREE, p, *args, tau, d, ref, np.zeros(_engine.plant_work_size(PLANT_TREE, n)))
        _engine.model_bias(PLANT_TREE_SHARED, model, q, dq, M0, b0, w)   # the memo at (q, dq)
        assert _engine.plant_accel(PLANT_TREE_SHARED, pk, *args, tau, d, acc, w)
        np.testing.assert_array_equal(acc, ref)


def _unshared(monkeypatch):
    from fixedtime.plants import tree

    monkeypatch.setattr(tree, "share_tree_model", lambda pcode, pp, mcode, mp: (pcode, pp, mcode))


@pytest.mark.parametrize("hold, noise", [("stage", 0.0), ("zoh", 0.0), ("stage", 1e-4), ("zoh", 1e-4)])
def test_sharing_the_model_evaluation_changes_a_run_by_round_off_only(panda_case, monkeypatch, hold, noise):
    """With the model a scaled copy of the plant (robot_case), the plant reuses the model's
    tree evaluation; forced off, the run evaluates the tree for both. With measurement noise
    the model is evaluated at the measured state and the memo does not apply (a miss)."""
    c = panda_case
    ctrl = make_controller("ftnsm", c.model)
    kw = dict(q0=c.q0, dq0=c.dq0, t_final=2.0, disturbance=c.disturbance, hold=hold,
              noise_q=noise, seed=3)
    shared = simulate(c.plant, ctrl, c.reference, **kw)
    _unshared(monkeypatch)
    plain = simulate(c.plant, ctrl, c.reference, **kw)
    assert shared.ok and plain.ok
    np.testing.assert_allclose(shared.q, plain.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shared.tau, plain.tau, rtol=0, atol=1e-8)


def test_a_batch_of_scaled_plants_shares_the_model_row_by_row(panda_case, monkeypatch):
    from fixedtime import simulate_batch

    c = panda_case
    ctrl = make_controller("ctc", c.model)
    plants = [c.plant.scaled(s) for s in (0.8, 1.0, 1.25)]
    q0 = np.tile(np.asarray(c.q0, float), (3, 1))
    kw = dict(q0=q0, t_final=1.0, window=(0.0, 1.0), disturbance=c.disturbance, save_every=1)
    from fixedtime.plants import tree as families
    from fixedtime.plants._compiled import PLANT_TREE_SHARED

    chosen = []
    real = families.share_tree_model
    monkeypatch.setattr(families, "share_tree_model", lambda *a: chosen.append(real(*a)) or chosen[-1])
    shared = simulate_batch(plants, ctrl, c.reference, **kw)
    assert chosen[0][0] == PLANT_TREE_SHARED
    np.testing.assert_allclose(chosen[0][1][:, -1], [0.9 / 0.8, 0.9, 0.9 / 1.25], rtol=1e-14)
    _unshared(monkeypatch)
    plain = simulate_batch(plants, ctrl, c.reference, **kw)
    assert (shared.status == "ok").all()
    np.testing.assert_allclose(shared.q, plain.q, rtol=0, atol=1e-12)
    # and each row is its own plant: the three runs differ
    assert np.abs(shared.q[0] - shared.q[2]).max() > 1e-4
