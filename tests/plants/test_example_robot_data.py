"""Every URDF of the installed example-robot-data, loaded as a PinocchioRobot: it loads (with the
joint count written here) or it is refused for the reason written here. A robot refused for an
inertia no body has is loaded again with ``inertia="balance"``, and that outcome is written here
(and with ``"from-geometry"``, the same outcome). docs/robots.md's list of the robots is this table.

Load only (no simulation): the whole walk takes about a second on one core (the largest file,
tiago_dual.urdf with 101 joints, under 0.1 s per load).
"""

from __future__ import annotations

import time
import warnings

import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime.plants import PinocchioRobot  # noqa: E402
from fixedtime.plants.pinocchio import InertiaRepairWarning, robots_dir  # noqa: E402

TRIANGLE = "breaks the triangle inequality"
NEGATIVE = "is not symmetric positive semi-definite"
NO_JOINT = "has no moving joint"
MASSLESS = "is not positive definite"  # the mass matrix at home: joints that move no mass
UNPARSED = "could not be parsed by Pinocchio"

#: URDF (relative to the robots folder) -> (as it is: joints or the reason it is refused,
#: with inertia="balance" and with "from-geometry": joints or the reason; None when the file
#: needs no repair).
#: Every robot loads with a fixed base (Pinocchio builds the URDF's root link fixed to the
#: world), legged robots and humanoids included.
ROBOTS = {
    "a1_description/urdf/a1.urdf": (12, None),
    "alex_description/urdf/alex_nub_hands.urdf": (19, None),
    "alex_description/urdf/alex_psyonic_hands.urdf": (TRIANGLE, 39),
    "alex_description/urdf/alex_sake_hands.urdf": (23, None),
    "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf": (13, None),
    "allegro_hand_description/urdf/allegro_left_hand.urdf": (TRIANGLE, 16),
    "allegro_hand_description/urdf/allegro_right_hand.urdf": (TRIANGLE, 16),
    "anymal_b_simple_description/robots/anymal-kinova.urdf": (TRIANGLE, 18),
    "anymal_b_simple_description/robots/anymal.urdf": (TRIANGLE, 12),
    "anymal_c_simple_description/urdf/anymal.urdf": (TRIANGLE, 12),
    "asr_twodof_description/urdf/TwoDofs.urdf": (2, None),
    "b1_description/urdf/b1-z1.urdf": (TRIANGLE, 19),
    "b1_description/urdf/b1.urdf": (TRIANGLE, 12),
    "baxter_description/urdf/baxter.urdf": (19, None),
    "bolt_description/robots/bolt.urdf": (6, None),
    "borinot_description/urdf/borinot_flying_arm_2.urdf": (2, None),
    "centauro_description/urdf/centauro.urdf": (39, None),
    "double_pendulum_description/urdf/double_pendulum.urdf": (2, None),
    "double_pendulum_description/urdf/double_pendulum_continuous.urdf": (2, None),
    "double_pendulum_description/urdf/double_pendulum_simple.urdf": (2, None),
    "finger_edu_description/robots/finger_edu.urdf": (3, None),
    "g1_description/urdf/g1_29dof_rev_1_0.urdf": (29, None),
    "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf": (43, None),
    "go1_description/urdf/go1.urdf": (TRIANGLE, 12),
    "go2_description/urdf/go2.urdf": (12, None),
    "hector_description/robots/quadrotor_base.urdf": (NO_JOINT, None),  # one rigid body
    "hextilt_description/urdf/hextilt_flying_arm_5.urdf": (5, None),
    "human_description/robots/human.urdf": (36, None),
    "hyq_description/robots/hyq_no_sensors.urdf": (TRIANGLE, 12),
    # zero inertias written with 1e-35 .. 1e-18 residue: within the round-off tolerance
    "icub_description/robots/icub.urdf": (32, None),
    "icub_description/robots/icub_reduced.urdf": (29, None),
    "iris_description/robots/iris.urdf": (4, None),
    "iris_description/robots/iris_simple.urdf": (NO_JOINT, None),
    "kinova_description/robots/kinova.urdf": (6, None),
    "laikago_description/urdf/laikago.urdf": (12, None),
    "panda_description/urdf/panda.urdf": (9, None),
    "panda_description/urdf/panda_collision.urdf": (9, None),
    "pr2_description/urdf/pr2.urdf": (TRIANGLE, 30),
    "quadruped_description/urdf/quadruped.urdf": (8, None),
    "romeo_description/urdf/romeo.urdf": (MASSLESS, None),  # massless finger links
    "romeo_description/urdf/romeo_laas_small.urdf": (TRIANGLE, MASSLESS),
    "romeo_description/urdf/romeo_small.urdf": (TRIANGLE, 31),
    "simple_humanoid_description/urdf/simple_humanoid.urdf": (29, None),
    "simple_humanoid_description/urdf/simple_humanoid_classical.urdf": (29, None),
    "so_arm_description/urdf/so100.urdf": (6, None),
    "so_arm_description/urdf/so101.urdf": (6, None),
    "solo_description/robots/solo.urdf": (8, None),
    "solo_description/robots/solo12.urdf": (12, None),
    "talos_data/robots/talos_full_v2.urdf": (44, None),
    "talos_data/robots/talos_full_v2_box.urdf": (44, None),
    "talos_data/robots/talos_left_arm.urdf": (7, None),
    "talos_data/robots/talos_reduced.urdf": (32, None),
    "talos_data/robots/talos_reduced_box.urdf": (32, None),
    "talos_data/robots/talos_reduced_corrected.urdf": (32, None),
    "tiago_description/robots/tiago.urdf": (NEGATIVE, 48),
    "tiago_description/robots/tiago_dual.urdf": (NEGATIVE, 101),
    "tiago_description/robots/tiago_no_hand.urdf": (NEGATIVE, 12),
    "tiago_pro_description/robots/tiago_pro.urdf": (33, None),
    "ur_description/urdf/ur10_joint_limited_robot.urdf": (6, None),
    "ur_description/urdf/ur10_robot.urdf": (6, None),
    "ur_description/urdf/ur3.urdf": (UNPARSED, None),  # a URDF fragment: a <robot> without a name
    "ur_description/urdf/ur3_gripper.urdf": (6, None),
    "ur_description/urdf/ur3_joint_limited_robot.urdf": (6, None),
    "ur_description/urdf/ur3_robot.urdf": (6, None),
    "ur_description/urdf/ur5_gripper.urdf": (6, None),
    "ur_description/urdf/ur5_joint_limited_robot.urdf": (6, None),
    "ur_description/urdf/ur5_robot.urdf": (6, None),
    "xarm_description/urdf/xarm7.urdf": (7, None),
    "z1_description/urdf/z1.urdf": (7, None),
}


def _outcome(path, inertia="check"):
    """The joint count, or the error's message."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", InertiaRepairWarning)
            return PinocchioRobot(path, inertia=inertia).n_dof
    except ValueError as exc:
        return str(exc)


def _agrees(outcome, expected):
    if isinstance(expected, int):
        return outcome == expected
    return isinstance(outcome, str) and expected in outcome


def test_every_installed_robot_loads_or_is_refused_for_its_reason():
    try:
        root = robots_dir()
    except ImportError as exc:
        pytest.skip(f"no example-robot-data: {exc}")
    files = sorted(p.relative_to(root).as_posix() for p in root.rglob("*.urdf"))
    assert files, f"no URDF under {root}"
    new = [f for f in files if f not in ROBOTS]
    assert not new, f"URDFs of this example-robot-data release that the table does not name: {new}"
    wrong, times = [], {}
    t_all = time.perf_counter()
    for rel in files:
        t0 = time.perf_counter()
        as_is, balanced = ROBOTS[rel]
        got = _outcome(root / rel)
        if not _agrees(got, as_is):
            wrong.append((rel, "as it is", as_is, got))
        if balanced is not None:
            assert isinstance(got, str) and ("triangle" in got or "semi-definite" in got), rel
            for mode in ("balance", "from-geometry"):  # the same outcome either way
                got = _outcome(root / rel, mode)
                if not _agrees(got, balanced):
                    wrong.append((rel, mode, balanced, got))
        times[rel] = time.perf_counter() - t0
    total = time.perf_counter() - t_all
    assert not wrong, "\n".join(f"{r} ({how}): expected {e!r}, got {str(g)[:300]!r}" for r, how, e, g in wrong)
    slowest = max(times, key=times.get)
    assert total < 60.0, f"the walk took {total:.1f} s (slowest {slowest}: {times[slowest]:.2f} s)"


def test_the_refusal_of_an_inertia_says_how_to_load_it():
    try:
        path = robots_dir() / "pr2_description/urdf/pr2.urdf"
    except ImportError as exc:
        pytest.skip(f"no example-robot-data: {exc}")
    if not path.is_file():
        pytest.skip("no PR2 in this example-robot-data release")
    msg = _outcome(path)
    assert "link 'sensor_mount_link'" in msg and "1 more link too ('double_stereo_link')" in msg, msg
    assert "inertia='balance'" in msg and "inertia='from-geometry'" in msg, msg
