"""A robot file that is physically wrong never runs: the URDF's numbers are checked
before Pinocchio reads them, and urdfdom's own messages end up in the one error
instead of on the terminal."""

from __future__ import annotations

import pytest

pytest.importorskip("pinocchio")

from fixedtime.cli import main  # noqa: E402
from fixedtime.plants.pinocchio import PinocchioRobot, check_urdf_numbers  # noqa: E402

_URDF = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="{com1}"/><mass value="{mass1}"/>
    <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.2 0 0"/><mass value="1.5"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="{jxyz}"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="{effort}" velocity="5"/></joint>
  <joint name="shoulder" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="30" velocity="5"/></joint>
</robot>
"""
GOOD = dict(com1="0 0 0.15", mass1="2.0", ixx="0.02", iyy="0.02", izz="0.01", jxyz="0 0 0.05", effort="40")


def _urdf(tmp_path, **change):
    f = tmp_path / "arm.urdf"
    f.write_text(_URDF.format(**{**GOOD, **change}))
    return f


def test_the_good_file_loads(tmp_path):
    r = PinocchioRobot(_urdf(tmp_path))
    assert r.n_dof == 2 and r.total_mass() == pytest.approx(3.5)


@pytest.mark.parametrize("change,words", [
    # urdfdom drops this inertial element with two "Error:" lines and Pinocchio loads l1 massless
    (dict(mass1="nan"), ["link 'l1'", "<mass>", "'nan'", "not finite"]),
    # Pinocchio itself would throw "The 3d inertia should be positive" as a traceback
    (dict(ixx="-0.5"), ["link 'l1'", "ixx=-0.5", "not symmetric positive semi-definite"]),
    # variants the two cases above do not name
    (dict(izz="inf"), ["link 'l1'", "izz='inf'", "not finite"]),
    (dict(ixx="0.01", iyy="0.01", izz="0.05"), ["link 'l1'", "triangle inequality", "0.05"]),
    (dict(com1="0 nan 0.15"), ["link 'l1'", "<origin>", "xyz='0 nan 0.15'"]),
    (dict(com1="0 0"), ["link 'l1'", "is not 3 numbers"]),
    (dict(mass1="-1"), ["link 'l1'", "negative mass", "'-1'"]),
    (dict(mass1="two"), ["link 'l1'", "value='two'"]),
    (dict(jxyz="0 0 inf"), ["joint 'yaw'", "<origin>", "not finite"]),
    (dict(effort="-40"), ["joint 'yaw'", "effort='-40'", "negative"]),
])
def test_a_wrong_number_is_refused_naming_the_link_and_value(tmp_path, capfd, change, words):
    f = _urdf(tmp_path, **change)
    with pytest.raises(ValueError) as e:
        PinocchioRobot(f)
    for w in words:
        assert w in str(e.value), (w, str(e.value))
    assert "arm.urdf" in str(e.value)
    with pytest.raises(ValueError):
        check_urdf_numbers(f)
    assert "Error" not in capfd.readouterr().err  # nothing from urdfdom reaches the terminal


def test_urdfdom_messages_go_into_the_error(tmp_path, capfd, monkeypatch):
    """A file urdfdom complains about, past fixedtime's own check, is refused with urdfdom's
    lines inside the error (the model would miss what the parser skipped)."""
    import fixedtime.plants.pinocchio as P

    f = _urdf(tmp_path, mass1="nan")
    monkeypatch.setattr(P, "check_urdf_numbers", lambda path, **kw: None)  # let the parser see the NaN
    with pytest.raises(ValueError) as e:
        PinocchioRobot(f)
    msg = str(e.value)
    assert "URDF parser reported errors" in msg and "mass [nan]" in msg, msg
    assert "Error" not in capfd.readouterr().err


def test_a_twice_locked_joint_gets_fixedtimes_message(capsys):
    with pytest.raises(ValueError, match=r"locked_joints names \['panda_finger_joint1'\] more than once"):
        PinocchioRobot("panda", locked_joints=["panda_finger_joint1", "panda_finger_joint1",
                                               "panda_finger_joint2"])
    rc = main(["simulate", "--robot", "panda", "--lock", "panda_finger_joint1", "--lock", "panda_finger_joint1",
               "--t-final", "0.01"])
    err = capsys.readouterr().err
    assert rc == 2 and "--lock names ['panda_finger_joint1'] more than once" in err, err


@pytest.mark.parametrize("command", [
    ["simulate", "--t-final", "0.01"],
    ["explore", "--no-browser"],
    ["certify", "--samples", "4", "--no-figures"],
    ["robustness", "--quick"],
    ["tune", "--controller", "ftnsm", "--trials", "1"],
])
def test_every_robot_command_refuses_the_file_before_running(tmp_path, capfd, command):
    f = _urdf(tmp_path, mass1="nan")
    argv = command[:1] + ["--robot", str(f)] + command[1:]
    if command[0] in ("certify", "robustness", "tune"):
        argv += ["--out", str(tmp_path / "out")]
    rc = main(argv)
    out, err = capfd.readouterr()
    assert rc == 2, (out, err)
    assert out == "", out  # not even a first progress line
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "link 'l1'" in lines[0] and "not finite" in lines[0], err
    assert not (tmp_path / "out" / "MANIFEST.json").exists()
