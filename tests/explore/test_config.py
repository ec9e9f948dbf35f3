"""The explorer's configurations, command line and gains file, without a browser."""

import importlib.util
import shlex
import sys
from dataclasses import fields

import numpy as np
import pytest

from fixedtime import cli, paper, robots
from fixedtime.controllers.anftsmc import ANFTSMCGains
from fixedtime.controllers.ctc import CTCGains
from fixedtime.controllers.factory import make_controller
from fixedtime.controllers.ftnsm import FTNSMGains
from fixedtime.disturbances import ScaledDisturbance
from fixedtime.explore.config import ExploreConfig, RobotSpec, gain_specs, gains_toml, run_config, to_command
from fixedtime.results import ARRAY_NAMES, Result
from fixedtime.simulate import simulate
from fixedtime.studies.tuning import read_gains_toml

T = 1.0  # short horizon: the tests compare runs, not their length


@pytest.mark.parametrize("name,gcls", [("ftnsm", FTNSMGains), ("anftsmc", ANFTSMCGains), ("ctc", CTCGains)])
def test_gain_inputs_cover_every_dataclass_field(name, gcls):
    specs = gain_specs(name)
    # every gain, plus the initial adaptive estimates h0 of the FTNSM (a controller field)
    extra = {"h0"} if name == "ftnsm" else set()
    assert {s.gain for s in specs} == {f.name for f in fields(gcls)} | extra
    assert {s.gain for s in specs if s.odd} == set(getattr(gcls, "ODD", ()))
    # the defaults shown are the dataclass's own (per joint where it has per-joint defaults)
    g0 = gcls()
    for s in specs:
        if s.gain == "h0":
            assert s.default == make_controller("ftnsm").h0[s.joint] == 0.0
            continue
        v = getattr(g0, s.gain)
        if s.joint is None:
            assert s.default == v
        else:
            expect = g0.per_joint(s.gain, 2)[s.joint] if v is None else v[s.joint]
            assert s.default == expect


@pytest.mark.parametrize("gains", [{"Theta1": 5}, {"Theta1": 8}, {"varphi": 1.2}, {"a1[1]": -1.0},
                                   {"Lambda_c": 0.5}, {"Theta4": 9}])
def test_bad_gain_raises_the_dataclass_message(gains):
    cfg = ExploreConfig(gains=gains)
    direct = {k.split("[")[0]: v for k, v in gains.items()}
    if "a1" in direct:
        direct["a1"] = (1.6, direct["a1"])
    with pytest.raises(ValueError) as ref:
        FTNSMGains(**direct)
    with pytest.raises(ValueError) as got:
        run_config(cfg)
    assert str(got.value) == str(ref.value)
    with pytest.raises(ValueError):
        gains_toml(cfg)


def test_anftsmc_rule_comes_from_its_dataclass():
    with pytest.raises(ValueError) as ref:
        ANFTSMCGains(alpha=1.5)
    with pytest.raises(ValueError) as got:
        run_config(ExploreConfig(controller="anftsmc", gains={"alpha": 1.5}))
    assert str(got.value) == str(ref.value)


def test_a_gain_key_that_is_not_an_input_is_refused_by_name():
    # "a1" is the dataclass field; the explorer's inputs are "a1[0]", "a1[1]" (one per joint):
    # it was left out without a word, and the run used the default a1
    with pytest.raises(ValueError, match=r"ftnsm has no gain input 'a1'; its inputs are .*a1\[0\], a1\[1\]"):
        run_config(ExploreConfig(gains={"a1": [1e200, 1.7]}))
    with pytest.raises(ValueError, match="ctc has no gain input 'alpha5'"):
        run_config(ExploreConfig(controller="ctc", gains={"alpha5": 0.6}))


def _independent(controller, settings, case=1, q0=None, scale=1.0, **kw):
    """The same run built directly from the library, not through the explorer."""
    s = paper.paper_case(case)
    ctrl = make_controller(controller, s.model, settings)
    dist = s.disturbance if scale == 1.0 else ScaledDisturbance(s.disturbance, scale)
    return simulate(s.plant, ctrl, s.reference, q0=s.q0 if q0 is None else q0, dq0=s.dq0, t_final=T, dt=1e-3,
                    disturbance=dist, **kw)


def test_run_config_equals_a_direct_simulate():
    cfg = ExploreConfig(gains={"alpha3": 1.3, "a2[0]": 0.9}, options={"uv": "printed"}, case=2, t_final=T,
                        disturbance_scale=2.0, torque_limit=30.0, noise_q=1e-4, control_period=0.002)
    res, _ = run_config(cfg)
    ref = _independent("ftnsm", {"alpha3": 1.3, "a2": (0.9, 1.3), "uv": "printed"}, case=2, scale=2.0,
                       torque_limit=30.0, noise_q=1e-4, control_period=0.002)
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)


CONFIGS = [
    ExploreConfig(t_final=T),
    ExploreConfig(gains={"Theta1": 11, "alpha3": 1.25, "a1[1]": 1.9, "Gamma": 0.02, "h0[1]": 0.25},
                  options={"j_coeff": "printed", "surface": "ni"}, case=3, t_final=T, torque_limit=35.5,
                  noise_q=2e-4, seed=0, control_period=0.005),
    ExploreConfig(controller="anftsmc", gains={"epsilon": 0.05, "k": 30.0}, options={"sign_convention": "outside"},
                  case=2, t_final=T, control_period=0.001),
    ExploreConfig(controller="ctc", gains={"Kp": 150.0}, options={"form": "torque_pd"}, t_final=T,
                  torque_limit=25.0),
]


@pytest.mark.parametrize("cfg", CONFIGS, ids=["defaults", "ftnsm", "anftsmc", "ctc"])
def test_copied_command_reproduces_the_run(cfg, tmp_path, capsys):
    line, notes = to_command(cfg)
    assert notes == []
    argv = shlex.split(line)
    assert argv[:2] == ["fixedtime", "simulate"]
    out = tmp_path / "run.npz"
    rc = cli.main(argv[1:] + ["--out", str(out)])
    assert rc == 0, capsys.readouterr()
    got = Result.load(out)
    res, _ = run_config(cfg)
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(got, name), getattr(res, name), err_msg=name)


def test_h0_inputs_set_the_initial_adaptive_estimates():
    """The two h0 inputs reach the controller (its state starts there) and a negative one shows
    the controller's own rule, as the gains do."""
    res, ctrl = run_config(ExploreConfig(gains={"h0[0]": 0.5, "h0[1]": 0.125}, t_final=0.01))
    assert ctrl.h0 == (0.5, 0.125)
    np.testing.assert_array_equal(res.controller_state[0], [0.5, 0.125])
    with pytest.raises(ValueError, match="h0"):
        run_config(ExploreConfig(gains={"h0[0]": -0.1}, t_final=0.01))


def test_command_names_only_changed_settings_and_says_what_it_cannot_express():
    line, notes = to_command(ExploreConfig())
    assert line == "fixedtime simulate --controller ftnsm --case 1"
    line, notes = to_command(ExploreConfig(q0=(0.3, 0.1), disturbance_scale=2.0))
    assert "--set" not in line
    assert len(notes) == 2 and "q0" in notes[0] and "disturbance scale 2" in notes[1]


@pytest.mark.parametrize("cfg", CONFIGS[1:], ids=["ftnsm", "anftsmc", "ctc"])
def test_gains_file_round_trips_through_simulate_gains(cfg, tmp_path, capsys):
    path = tmp_path / "gains.toml"
    path.write_text(gains_toml(cfg))
    name, table = read_gains_toml(path, cfg.controller)
    assert name == cfg.controller
    expect = cfg.settings()
    assert set(table) == set(expect)
    for k, v in expect.items():
        assert table[k] == v, k
    # the file drives the CLI to the same run (scenario flags given separately)
    line, _ = to_command(ExploreConfig(controller=cfg.controller, case=cfg.case, t_final=T,
                                       torque_limit=cfg.torque_limit, noise_q=cfg.noise_q,
                                       control_period=cfg.control_period))
    out = tmp_path / "run.npz"
    assert cli.main(shlex.split(line)[1:] + ["--gains", str(path), "--out", str(out)]) == 0, capsys.readouterr()
    res, _ = run_config(cfg)
    np.testing.assert_array_equal(Result.load(out).q, res.q)


def test_explore_command_is_listed_and_rejects_a_bad_port(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    assert "explore" in capsys.readouterr().out
    assert cli.main(["explore", "--port", "70000", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert "--port must be in 0..65535" in err and "Traceback" not in err


# ---- a URDF robot (explore --robot) ------------------------------------------------------------------
needs_pinocchio = pytest.mark.skipif(importlib.util.find_spec("pinocchio") is None,
                                     reason="needs the robots extra (Pinocchio, example-robot-data)")
TR = 0.2  # robot runs: a short horizon keeps the test time low
PANDA = RobotSpec("panda", mass_error=0.2, amplitude=0.3, omega=2.0, scale_gains=True)
LOCK7 = RobotSpec("panda", lock=("panda_finger_joint1", "panda_finger_joint2", "panda_joint7"))


@needs_pinocchio
def test_robot_gain_inputs_have_one_field_per_joint():
    cfg = ExploreConfig(robot=LOCK7)
    assert cfg.n_dof == 6
    specs = {s.key: s for s in cfg.gain_specs()}
    assert [k for k in specs if k.startswith("a1[")] == [f"a1[{i}]" for i in range(6)]
    g = FTNSMGains()
    for i in range(6):  # the dataclass's own per-joint defaults for n = 6 (the paper's first value)
        assert specs[f"a1[{i}]"].default == g.per_joint("a1", 6)[i]
        assert specs[f"a2[{i}]"].default == g.per_joint("a2", 6)[i]
    assert [k for k in specs if k.startswith("h0[")] == ["h0[0]", "h0[1]"]  # (h1_hat, h2_hat) for any n


@needs_pinocchio
def test_robot_run_config_equals_a_direct_simulate():
    """The explorer's robot run against one built here from fixedtime.robots, bit for bit."""
    cfg = ExploreConfig(robot=PANDA, gains={"alpha4": 2.5, "a2[3]": 0.9}, options={"uv": "printed"},
                        disturbance_scale=0.5, torque_limit=60.0, control_period=0.002, t_final=TR)
    res, ctrl = run_config(cfg)
    s = robots.robot_case("panda", mass_error=0.2, amplitude=0.3, omega=2.0, disturbance_scale=0.5)
    kappa = robots.robust_gain_scale(s.plant, s.model, s.disturbance)
    settings = {**robots.scaled_gain_settings("ftnsm", kappa), "alpha4": 2.5,
                "a2": (0.7, 0.7, 0.7, 0.9, 0.7, 0.7, 0.7), "uv": "printed"}
    assert FTNSMGains().per_joint("a2", 7)[0] == 0.7
    ref = simulate(s.plant, make_controller("ftnsm", s.model, settings), s.reference, q0=s.q0, dq0=s.dq0,
                   t_final=TR, dt=1e-3, disturbance=s.disturbance, torque_limit=60.0, control_period=0.002)
    assert res.n_dof == 7 and ctrl.gains.alpha3 == pytest.approx(0.9 * kappa, rel=1e-15)
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(res, name), getattr(ref, name), err_msg=name)


ROBOT_CONFIGS = [
    ExploreConfig(robot=PANDA, gains={"Theta1": 11, "a1[6]": 1.9, "Gamma": 0.02}, disturbance_scale=1.5,
                  noise_q=1e-4, seed=3, t_final=TR),
    ExploreConfig(controller="anftsmc", robot=LOCK7, gains={"k": 40.0}, disturbance_scale=0.0, torque_limit=50.0,
                  t_final=TR),
]


@needs_pinocchio
@pytest.mark.parametrize("cfg", ROBOT_CONFIGS, ids=["panda-ftnsm-scaled", "panda6-anftsmc"])
def test_robot_copied_command_reproduces_the_run(cfg, tmp_path, capsys):
    line, notes = to_command(cfg)
    assert notes == []
    argv = shlex.split(line)
    assert argv[:2] == ["fixedtime", "simulate"] and "--case" not in argv
    assert argv[argv.index("--robot") + 1] == "panda"
    out = tmp_path / "run.npz"
    rc = cli.main(argv[1:] + ["--out", str(out)])
    assert rc == 0, capsys.readouterr()
    got = Result.load(out)
    res, _ = run_config(cfg)
    assert got.n_dof == cfg.n_dof
    for name in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(got, name), getattr(res, name), err_msg=name)


@needs_pinocchio
def test_robot_gains_file_drives_simulate_robot(tmp_path, capsys):
    cfg = ROBOT_CONFIGS[0]
    path = tmp_path / "gains.toml"
    path.write_text(gains_toml(cfg))
    _, table = read_gains_toml(path, "ftnsm")
    assert len(table["a1"]) == 7 and table["a1"][6] == 1.9 and table["alpha5"] == cfg.settings()["alpha5"]
    # the file alone (no --scale-gains, no --set) gives the same run
    flags = cfg.robot.flags(cfg.disturbance_scale)
    flags.remove("--scale-gains")
    out = tmp_path / "run.npz"
    argv = ["simulate", "--controller", "ftnsm", *flags, "--t-final", str(TR), "--noise-q", "0.0001", "--seed", "3",
            "--gains", str(path), "--out", str(out)]
    assert cli.main(argv) == 0, capsys.readouterr()
    np.testing.assert_array_equal(Result.load(out).q, run_config(cfg)[0].q)


@needs_pinocchio
def test_robot_command_notes_a_custom_start_and_names_only_changed_flags():
    line, notes = to_command(ExploreConfig(robot=RobotSpec("panda")))
    assert line == "fixedtime simulate --controller ftnsm --robot panda"
    line, _ = to_command(ExploreConfig(robot=RobotSpec("panda"), disturbance_scale=0.0))
    assert line == "fixedtime simulate --controller ftnsm --robot panda --disturbance 0.0"
    home = ExploreConfig(robot=RobotSpec("panda")).robot_setup()[0].q0
    _, notes = to_command(ExploreConfig(robot=RobotSpec("panda"), q0=tuple(home + 0.1)))
    assert len(notes) == 1 and "q0" in notes[0] and "home posture" in notes[0]


@needs_pinocchio
def test_explore_robot_errors_are_one_line(capsys):
    assert cli.main(["explore", "--robot", "no_such_robot", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'no_such_robot'" in err and "panda" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert cli.main(["explore", "--robot", "panda", "--mass-error", "1.5", "--no-browser"]) == 2
    assert "--mass-error must be in (-1, 1)" in capsys.readouterr().err  # the flag, not the argument
    assert cli.main(["explore", "--lock", "panda_joint7", "--no-browser"]) == 2
    assert "--lock applies to --robot runs only" in capsys.readouterr().err


def test_explore_robot_without_pinocchio_is_one_line(capsys, monkeypatch):
    """No Pinocchio (here: hidden from the import system): exit 2 with the install hint, no traceback."""
    monkeypatch.setitem(sys.modules, "pinocchio", None)  # a URDF read earlier in this process hides nothing
    assert cli.main(["explore", "--robot", "panda", "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert "needs the Pinocchio library" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_robot_spec_takes_simulates_robot_flags_and_defaults():
    for command in ("simulate", "explore"):  # one declaration of the flags, read the same way
        args = cli.build_parser().parse_args([command, "--robot", "panda"])
        assert RobotSpec.from_args(args) == RobotSpec("panda")
        args = cli.build_parser().parse_args([command, "--robot", "ur5", "--mass-error", "0.3", "--lock", "a",
                                              "--lock", "b", "--omega", "2", "--scale-gains"])
        assert RobotSpec.from_args(args) == RobotSpec("ur5", mass_error=0.3, lock=("a", "b"), omega=2.0,
                                                      scale_gains=True)
    assert RobotSpec("panda").flags(1.0) == ["--robot", "panda"]  # the default scale is not written
    assert RobotSpec("panda").flags(0.0) == ["--robot", "panda", "--disturbance", "0.0"]
    for bad in ((), ("",), (3,)):  # "lock nothing" has no command line: refused
        with pytest.raises(ValueError, match="lock must name the joints"):
            RobotSpec("panda", lock=bad)
    with pytest.raises(ValueError, match="robot must be"):
        RobotSpec("")
