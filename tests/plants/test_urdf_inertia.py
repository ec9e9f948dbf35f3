"""Physically impossible link inertias in a URDF: refused by default, naming the link, the
numbers and the rule; repaired on request (``inertia="balance"`` / ``"from-geometry"``,
``--inertia``); round-off-size violations accepted.

The references are independent of the code under test: numpy's eigenvalues of the inertias
written in the repaired file, the closed forms of a uniform box, cylinder and sphere, and the
mass matrix of a one-joint arm, which about its axis is the link's moment of inertia.
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime.cli import main  # noqa: E402
from fixedtime.plants import PinocchioRobot  # noqa: E402
from fixedtime.plants.pinocchio import (INERTIA_ATOL, INERTIA_MODES, INERTIA_RTOL, InertiaRepairWarning,  # noqa: E402
                                        check_urdf_numbers, robots_dir)

KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")

#: the three robots of example-robot-data that Pinocchio and ROS load and fixedtime refused,
#: with the link named first and the rule it breaks
REFUSED = {
    "tiago": ("tiago_description/robots/tiago.urdf", "base_antenna_left_link", "not symmetric positive semi-definite"),
    "pr2": ("pr2_description/urdf/pr2.urdf", "sensor_mount_link", "triangle inequality"),
    "allegro_right_hand": ("allegro_hand_description/urdf/allegro_right_hand.urdf", "link_3.0",
                           "triangle inequality"),
}


def _installed(rel):
    try:
        path = robots_dir() / rel
    except ImportError as exc:
        pytest.skip(f"no example-robot-data: {exc}")
    if not path.is_file():
        pytest.skip(f"{rel} is not in this example-robot-data release")
    return path


def _inertias(xml_text):
    """{link name: 3x3 rotational inertia} of every link of a URDF text that has one."""
    out = {}
    for link in ET.fromstring(xml_text).iter("link"):
        i = link.find("inertial/inertia")
        if i is None:
            continue
        v = {k: float(i.get(k, "0")) for k in KEYS}
        out[link.get("name")] = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                                          [v["ixz"], v["iyz"], v["izz"]]])
    return out


def _a_body_has(I):
    """PSD and the triangle inequality, by numpy's eigenvalues, to 1e-12 of the largest moment."""
    lam = np.linalg.eigvalsh(I)
    tol = 1e-12 * max(abs(lam).max(), 1e-300)
    return lam[0] >= -tol and lam[2] <= lam[0] + lam[1] + tol


def _quiet(fn, *a, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InertiaRepairWarning)
        return fn(*a, **kw)


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_the_three_robots_are_refused_by_default_naming_link_numbers_rule_and_option(name):
    rel, link, rule = REFUSED[name]
    path = _installed(rel)
    with pytest.raises(ValueError) as e:
        PinocchioRobot(path)
    msg = str(e.value)
    assert "\n" not in msg
    for words in (path.name, f"link {link!r}", rule, "principal moment", "round-off tolerance",
                  "inertia='balance'", "inertia='from-geometry'"):
        assert words in msg, (words, msg)
    # the numbers: the link's inertia as the file writes it
    el = next(lk for lk in ET.parse(path).getroot().iter("link") if lk.get("name") == link)
    attrs = el.find("inertial/inertia").attrib
    assert " ".join(f"{k}={attrs.get(k, '0')}" for k in KEYS) in msg, msg


@pytest.mark.parametrize("mode", ["balance", "from-geometry"])
@pytest.mark.parametrize("name", sorted(REFUSED))
def test_the_three_robots_load_repaired_and_every_inertia_is_a_bodys(name, mode):
    rel, link, _ = REFUSED[name]
    path = _installed(rel)
    with pytest.warns(InertiaRepairWarning, match=rf"inertia='{mode}' repaired .*link '{link}'"):
        robot = PinocchioRobot(path, inertia=mode, armature=0.01)
    assert robot.inertia == mode
    assert link in [r.link for r in robot.inertia_repairs]
    M = robot.mass_matrix(robot.home())
    assert np.all(np.linalg.eigvalsh(M) > 0)
    checked = check_urdf_numbers(path, inertia=mode)
    before, after = _inertias(path.read_text()), _inertias(checked.xml)
    assert before.keys() == after.keys()
    changed = {r.link for r in checked.repairs}
    for lk, I in after.items():
        assert _a_body_has(I), (lk, np.linalg.eigvalsh(I))
        if lk not in changed:
            np.testing.assert_array_equal(I, before[lk])  # the other links as the file writes them
        else:
            assert not _a_body_has(before[lk]), lk
            # what the record says is what the file now holds
            rec = next(r for r in checked.repairs if r.link == lk)
            np.testing.assert_allclose(rec.after, np.linalg.eigvalsh(I), rtol=0, atol=1e-15)
            np.testing.assert_allclose(rec.before, np.linalg.eigvalsh(before[lk]), rtol=0, atol=1e-15)


def test_balance_raises_the_two_smaller_moments_and_keeps_the_axes():
    """PR2's sensor_mount_link, diag(0.001, 0.001, 0.01): the largest moment exceeds the sum of the
    other two by 0.008, so each is raised by 0.004; Tiago's antenna: the negative moment is
    clipped to 0 first, then the same. The principal axes stay (the matrix is diagonal in the
    file's eigenvectors) and the largest moment is kept."""
    pr2 = _installed(REFUSED["pr2"][0])
    after = _inertias(check_urdf_numbers(pr2, inertia="balance").xml)
    np.testing.assert_allclose(after["sensor_mount_link"], np.diag([0.005, 0.005, 0.01]), rtol=0, atol=1e-15)
    tiago = _installed(REFUSED["tiago"][0])
    I0 = _inertias(tiago.read_text())["base_antenna_left_link"]
    I1 = _inertias(check_urdf_numbers(tiago, inertia="balance").xml)["base_antenna_left_link"]
    lam0, V = np.linalg.eigh(I0)
    assert lam0[0] < 0  # the file's smallest moment is negative
    c = lam0[2]
    b = lam0[1]
    excess = c - 0.0 - b
    expected = np.array([0.5 * excess, b + 0.5 * excess, c])
    D = V.T @ I1 @ V
    np.testing.assert_allclose(np.diag(D), expected, rtol=1e-12, atol=0)
    np.testing.assert_allclose(D - np.diag(np.diag(D)), 0.0, atol=1e-12 * c)
    assert expected[2] == pytest.approx(expected[0] + expected[1], rel=1e-12)  # on the boundary, not past it


# ---- from-geometry on a URDF written here ------------------------------------------------------
_ONE = """<robot name="one"><link name="base"/>
<link name="b">
  <inertial><origin xyz="0 0 0" rpy="{irpy}"/><mass value="{m}"/>
    <inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>
  {geometry}
</link>
<joint name="j" type="revolute"><parent link="base"/><child link="b"/><axis xyz="0 0 1"/>
  <limit effort="5" velocity="1" lower="-1" upper="1"/></joint></robot>"""
#: a link whose file inertia breaks the triangle inequality (0.01 > 0.001 + 0.001)
BAD = dict(ixx="0.001", iyy="0.001", izz="0.01", irpy="0 0 0")


def _one(tmp_path, geometry, name="one.urdf", **kw):
    f = tmp_path / name
    f.write_text(_ONE.format(geometry=geometry, **{**BAD, "m": "2.0", **kw}))
    return f


def _box(a, b, c, rpy="0 0 0", tag="collision"):
    return f'<{tag}><origin xyz="0 0 0.1" rpy="{rpy}"/><geometry><box size="{a} {b} {c}"/></geometry></{tag}>'


def test_from_geometry_gives_the_box_closed_form(tmp_path):
    m, a, b, c = 2.0, 0.1, 0.2, 0.3
    f = _one(tmp_path, _box(a, b, c))
    with pytest.raises(ValueError, match="link 'b'.*triangle inequality"):
        PinocchioRobot(f)
    I = _inertias(check_urdf_numbers(f, inertia="from-geometry").xml)["b"]
    np.testing.assert_allclose(I, np.diag([m / 12 * (b * b + c * c), m / 12 * (a * a + c * c),
                                           m / 12 * (a * a + b * b)]), rtol=1e-14, atol=0)
    robot = _quiet(PinocchioRobot, f, inertia="from-geometry")
    # one joint about z through the centre of mass: M = Izz of the box
    assert robot.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(m / 12 * (a * a + b * b), rel=1e-13)
    assert robot.inertia_repairs[0].rule == "from-geometry (collision box)"
    assert robot.total_mass() == pytest.approx(m)  # the file's mass stays


def test_from_geometry_turns_the_shape_into_the_inertial_frame(tmp_path):
    """A box turned 90 degrees about z swaps its x and y moments; an inertial frame turned the
    same way swaps them back."""
    m, a, b, c = 2.0, 0.1, 0.2, 0.3
    Ia, Ib, Ic = m / 12 * (b * b + c * c), m / 12 * (a * a + c * c), m / 12 * (a * a + b * b)
    turned = _one(tmp_path, _box(a, b, c, rpy=f"0 0 {math.pi / 2}"), "turned.urdf")
    I = _inertias(check_urdf_numbers(turned, inertia="from-geometry").xml)["b"]
    np.testing.assert_allclose(I, np.diag([Ib, Ia, Ic]), rtol=0, atol=1e-15)
    both = _one(tmp_path, _box(a, b, c, rpy=f"0 0 {math.pi / 2}"), "both.urdf", irpy=f"0 0 {math.pi / 2}")
    I = _inertias(check_urdf_numbers(both, inertia="from-geometry").xml)["b"]
    np.testing.assert_allclose(I, np.diag([Ia, Ib, Ic]), rtol=0, atol=1e-15)


@pytest.mark.parametrize("geometry,expected", [
    ('<collision><geometry><cylinder radius="0.05" length="0.4"/></geometry></collision>',
     [2.0 / 12 * (3 * 0.05 ** 2 + 0.4 ** 2)] * 2 + [2.0 * 0.05 ** 2 / 2]),
    ('<visual><geometry><sphere radius="0.1"/></geometry></visual>', [0.4 * 2.0 * 0.1 ** 2] * 3),
    # collision before visual, a mesh skipped
    ('<visual><geometry><sphere radius="9"/></geometry></visual><collision><geometry><mesh filename="x.stl"/>'
     '</geometry></collision><collision><geometry><box size="0.1 0.2 0.3"/></geometry></collision>',
     [2.0 / 12 * 0.13, 2.0 / 12 * 0.10, 2.0 / 12 * 0.05]),
])
def test_from_geometry_cylinder_sphere_and_which_shape(tmp_path, geometry, expected):
    f = _one(tmp_path, geometry)
    I = _inertias(check_urdf_numbers(f, inertia="from-geometry").xml)["b"]
    np.testing.assert_allclose(I, np.diag(expected), rtol=1e-14, atol=0)


def test_from_geometry_without_a_shape_balances_and_says_so(tmp_path):
    f = _one(tmp_path, '<visual><geometry><mesh filename="x.stl"/></geometry></visual>')
    with pytest.warns(InertiaRepairWarning, match=r"link 'b' \(balance \(no box, cylinder or sphere\)\)"):
        robot = PinocchioRobot(f, inertia="from-geometry")
    assert robot.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.01)  # izz kept, ixx, iyy raised to 0.005


def test_a_bad_geometry_number_is_named(tmp_path):
    f = _one(tmp_path, '<collision><geometry><box size="0.1 nan 0.3"/></geometry></collision>')
    with pytest.raises(ValueError, match=r"link 'b' <collision> <box>: size='0.1 nan 0.3' is not finite"):
        PinocchioRobot(f, inertia="from-geometry")


# ---- the round-off tolerance ---------------------------------------------------------------------
@pytest.mark.parametrize("scale", [1.0, 1e-6])
def test_a_round_off_violation_is_accepted_at_any_scale(tmp_path, scale):
    """izz exceeds ixx + iyy by 5e-6 of itself (a file that rounds a flat plate's numbers to 6
    digits): accepted and clipped onto the boundary, at 1 kg m^2 as at 1e-6 (the tolerance is
    relative)."""
    assert 5e-6 < INERTIA_RTOL
    ixx = 0.5 * scale
    izz = 2 * ixx * (1 + 5e-6)
    f = _one(tmp_path, "", ixx=repr(ixx), iyy=repr(ixx), izz=repr(izz))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a round-off clip is no repair to warn about
        robot = PinocchioRobot(f)
    (rec,) = robot.inertia_repairs
    assert rec.rule == "round-off" and rec.link == "b"
    assert rec.after[2] == pytest.approx(rec.after[0] + rec.after[1], rel=1e-14)
    assert robot.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(izz, rel=1e-14)  # the largest moment kept
    assert abs(rec.after[0] - ixx) <= 5e-6 * izz  # moved by no more than the violation


@pytest.mark.parametrize("scale", [1.0, 1e-6])
def test_a_violation_above_the_tolerance_is_refused_at_any_scale(tmp_path, scale):
    ixx = 0.5 * scale
    f = _one(tmp_path, "", ixx=repr(ixx), iyy=repr(ixx), izz=repr(2 * ixx * (1 + 1e-4)))
    with pytest.raises(ValueError, match="link 'b'.*triangle inequality"):
        PinocchioRobot(f)


def test_zero_inertia_with_round_off_residue_loads(tmp_path):
    """iCub writes zero inertias with 1e-35 .. 1e-18 residue: below the absolute floor."""
    assert 1e-20 < INERTIA_ATOL
    f = _one(tmp_path, "", ixx="-1e-20", iyy="-1e-20", izz="0")
    robot = PinocchioRobot(f, armature=0.1)
    assert robot.inertia_repairs[0].rule == "round-off"
    assert robot.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.1, abs=1e-15)


def test_a_body_inertia_is_left_exactly_as_written(tmp_path):
    f = _one(tmp_path, "", ixx="0.5", iyy="0.5", izz="1.0")  # a flat plate: on the boundary
    checked = check_urdf_numbers(f)
    assert checked.repairs == () and checked.xml is None
    assert PinocchioRobot(f).inertia_repairs == ()


# ---- the option's own errors, and the command line --------------------------------------------
def test_an_unknown_mode_lists_the_modes(tmp_path):
    f = _one(tmp_path, "")
    with pytest.raises(ValueError) as e:
        PinocchioRobot(f, inertia="fix")
    assert all(repr(m) in str(e.value) for m in INERTIA_MODES) and "'fix'" in str(e.value)


def test_scaled_copies_keep_the_mode_and_repairs(tmp_path):
    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    robot = _quiet(PinocchioRobot, f, inertia="from-geometry")
    model = robot.nominal(0.9)
    assert model.inertia == "from-geometry" and model.inertia_repairs == robot.inertia_repairs
    assert model.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(0.9 * robot.mass_matrix(np.zeros(1))[0, 0])
    assert "inertia='from-geometry'" in repr(robot)
    assert robot != _quiet(PinocchioRobot, _one(tmp_path, _box(0.1, 0.2, 0.3)), inertia="balance")


def test_simulate_refuses_then_repairs_on_the_command_line(tmp_path, capfd):
    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    rc = main(["simulate", "--robot", str(f), "--t-final", "0.01"])
    out, err = capfd.readouterr()
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1, err
    assert "link 'b'" in err and "--inertia balance" in err and "--inertia from-geometry" in err, err
    assert "inertia='" not in err  # the flag, not the library's argument
    rc = main(["simulate", "--robot", str(f), "--inertia", "from-geometry", "--t-final", "0.01",
               "--controller", "ctc"])
    out, err = capfd.readouterr()
    assert rc == 0 and "status=ok" in out, (out, err)
    # the repair is reported, one line
    assert ("fixedtime simulate: warning: one.urdf: --inertia from-geometry repaired 1 link whose rotational "
            "inertia no body has: link 'b' (from-geometry (collision box))") in err, err
    rc = main(["simulate", "--inertia", "balance", "--t-final", "0.01"])
    assert rc == 2 and "--inertia applies to --robot runs only" in capfd.readouterr().err


def test_the_command_line_prints_a_repair_as_one_warning_line(tmp_path):
    """Outside pytest's warning capture: a subprocess, as a user runs it."""
    import subprocess
    import sys

    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    r = subprocess.run([sys.executable, "-m", "fixedtime", "simulate", "--robot", str(f), "--inertia", "balance",
                        "--t-final", "0.01", "--controller", "ctc"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("fixedtime simulate: warning: one.urdf: --inertia balance repaired 1 link"), lines
    assert "link 'b' (balance): principal moments (0.001, 0.001, 0.01) -> (0.005, 0.005, 0.01) kg m^2" in lines[0]


# ---- every command that takes --robot takes --inertia, and its study gets it -----------------
_COMMANDS = {
    "simulate": ["--t-final", "0.01"],
    "explore": ["--no-browser"],
    "certify": ["--samples", "4", "--no-figures", "--executor", "none"],
    "robustness": ["--quick", "--executor", "none"],
    "tune": ["--controller", "ftnsm", "--trials", "1"],
}


def _argv(command, f, tmp_path, *extra):
    argv = [command, "--robot", str(f), *_COMMANDS[command], *extra]
    if command in ("certify", "robustness", "tune"):
        argv += ["--out", str(tmp_path / "out")]
    return argv


@pytest.mark.parametrize("command", sorted(_COMMANDS))
def test_every_robot_command_refuses_the_file_naming_the_flag_that_repairs_it(tmp_path, capfd, command):
    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    rc = main(_argv(command, f, tmp_path))
    out, err = capfd.readouterr()
    assert rc == 2 and out == "", (out, err)  # not even a first progress line
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    for words in ("link 'b'", "triangle inequality", "--inertia balance", "--inertia from-geometry"):
        assert words in lines[0], (words, lines[0])
    assert not (tmp_path / "out" / "MANIFEST.json").exists()


@pytest.mark.parametrize("command", ["certify", "robustness", "tune"])
def test_inertia_without_robot_is_refused(tmp_path, capsys, command):
    argv = [command, *_COMMANDS[command], "--inertia", "balance", "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    assert "--inertia balance applies to --robot runs only" in capsys.readouterr().err


class _Stop(ValueError):
    pass


def test_the_studies_get_the_mode_and_build_the_repaired_robot(tmp_path, monkeypatch, capfd):
    """--inertia reaches each study's settings, and the study's own robot builder (the one its
    workers call) builds the repaired robot from them."""
    import fixedtime.studies.certify as certify_pkg
    import fixedtime.studies.robustness as robustness_pkg
    import fixedtime.studies.tuning as tuning_pkg
    from fixedtime.commands.explore import base_config
    from fixedtime.cli import build_parser
    from fixedtime.studies.certify.case import case_of
    from fixedtime.studies.robustness.study import _setup
    from fixedtime.studies.tuning.objective import robot_setup

    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    seen = {}

    def stop(name):
        def fake(*args, **kw):
            seen[name] = (args, kw)
            raise _Stop(f"{name} stopped here")
        return fake

    monkeypatch.setattr(robustness_pkg, "run", stop("robustness"))
    monkeypatch.setattr(certify_pkg, "certify", stop("certify"))
    monkeypatch.setattr(tuning_pkg, "tune", stop("tune"))
    for command in ("robustness", "certify", "tune"):
        assert main(_argv(command, f, tmp_path, "--inertia", "from-geometry")) == 2
        assert f"{command} stopped here" in capfd.readouterr().err
    cfg = seen["robustness"][0][0]
    settings = seen["certify"][1]["settings"]
    spec = seen["tune"][1]["spec"]
    assert cfg.inertia == settings.inertia == spec.inertia == "from-geometry"
    assert settings.as_dict()["inertia"] == "from-geometry"  # and so the certificate's fingerprint
    assert spec.as_stored()["inertia"] == "from-geometry"    # and the stored study
    explore_cfg = base_config(build_parser().parse_args(["explore", "--robot", str(f), "--inertia", "from-geometry",
                                                         "--no-browser"]))
    assert explore_cfg.robot.inertia == "from-geometry"
    assert "--inertia from-geometry" in " ".join(explore_cfg.robot.flags(1.0))
    m, a, b = 2.0, 0.1, 0.2
    izz = m / 12 * (a * a + b * b)  # the box's moment about the joint axis
    for plant in (_setup(cfg)[0].plant, case_of(str(f), True, settings.inertia).setup.plant,
                  robot_setup(str(f), spec.inertia).plant, explore_cfg.robot_setup()[0].plant):
        assert plant.inertia == "from-geometry"
        assert plant.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(izz, rel=1e-13)


def test_a_robustness_run_records_the_mode_and_the_repairs(tmp_path, capfd):
    import json

    f = _one(tmp_path, _box(0.1, 0.2, 0.3))
    out = tmp_path / "out"
    rc = main(["robustness", "--robot", str(f), "--inertia", "balance", "--quick", "--factor", "param_scale",
               "--executor", "none", "--out", str(out), "--format", "png"])
    assert rc == 0, capfd.readouterr().err
    manifest = json.loads((out / "MANIFEST.json").read_text())
    assert manifest["settings"]["inertia"] == "balance"
    assert manifest["command"].endswith("--inertia balance")
    (line,) = manifest["settings"]["inertia_repairs"]
    assert line == "link 'b' (balance): principal moments (0.001, 0.001, 0.01) -> (0.005, 0.005, 0.01) kg m^2"
    assert line in (out / "ROBUSTNESS.md").read_text()
