"""Tests of ``fixedtime simulate`` and ``fixedtime --help`` (through cli.main)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from fixedtime import cli
from fixedtime.controllers import AdaptiveFTNSM, ANFTSMC, ComputedTorque
from fixedtime.controllers.factory import settable_names
from fixedtime.results import ARRAY_NAMES, Result

ARRAYS = {"t", "q", "dq", "q_ref", "dq_ref", "tau", "controller_state"}


def run_cli(args, capsys):
    rc = cli.main(args)
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("controller,nx", [("ctc", 0), ("ftnsm", 2), ("anftsmc", 6)])
@pytest.mark.parametrize("case", [1, 2, 3])
def test_simulate_writes_result(tmp_path, capsys, controller, nx, case):
    out = tmp_path / f"{controller}-{case}.npz"
    rc, stdout, err = run_cli(["simulate", "--controller", controller, "--case", str(case), "--t-final", "0.2",
                               "--out", str(out)], capsys)
    assert rc == 0, err
    assert out.exists()
    with np.load(out, allow_pickle=False) as data:
        assert set(data.files) == ARRAYS | {"metadata"}
        meta = json.loads(str(data["metadata"]))
        assert data["t"].shape == (201,) and data["q"].shape == (201, 2)
        assert data["controller_state"].shape == (201, nx)
        q0 = {1: (0.5, 0.2), 2: (1.0, -0.5), 3: (-0.2, 0.6)}[case]  # Table 1
        np.testing.assert_array_equal(data["q"][0], q0)
        np.testing.assert_array_equal(data["dq"][0], [0.0, 0.0])
    assert meta["status"] == "ok" and meta["settings"]["controller"] == controller
    assert meta["settings"]["dt"] == 1e-3 and meta["settings"]["t_final"] == 0.2
    assert "PaperDisturbance" in meta["settings"]["disturbance"]
    # one-line summary: status, RMS per joint, wall time
    line = stdout.strip().splitlines()[-1]
    assert line.startswith(f"{controller} case {case}: status=ok")
    assert "rms_error=[" in line and "wall=" in line and str(out) in line
    res = Result.load(out)
    assert res.ok and set(ARRAY_NAMES) == ARRAYS


def test_simulate_hold_and_dt(tmp_path, capsys):
    out = tmp_path / "zoh.npz"
    rc, _, err = run_cli(["simulate", "--controller", "ftnsm", "--t-final", "0.1", "--dt", "0.002", "--hold", "zoh",
                          "--out", str(out)], capsys)
    assert rc == 0, err
    res = Result.load(out)
    assert res.settings["hold"] == "zoh" and res.settings["dt"] == 0.002 and res.t.shape == (51,)


def test_simulate_without_out_prints_summary(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, _ = run_cli(["simulate", "--controller", "ctc", "--t-final", "0.05"], capsys)
    assert rc == 0 and "status=ok" in out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("controller", ["ctc", "ftnsm", "anftsmc"])
def test_unknown_setting_lists_allowed(capsys, controller):
    rc, _, err = run_cli(["simulate", "--controller", controller, "--t-final", "0.01", "--set", "bogus=1"], capsys)
    assert rc == 2
    assert "unknown setting(s) ['bogus']" in err
    for name in settable_names(controller):
        assert name in err


@pytest.mark.parametrize("controller,item,pattern", [
    ("ftnsm", "uv=sat", "uv must be one of linear|printed|corless; got 'sat'"),
    ("ftnsm", "j_coeff=literal", "j_coeff must be one of derived|printed"),
    ("ftnsm", "surface=ftsm", "surface must be one of ftnsm|huang_jia|ni"),
    ("ftnsm", "theta_switch=3", "theta_switch must be one of norm|element"),
    ("ftnsm", "Gamma=-1", "Gamma must be > 0"),
    ("ftnsm", "Theta1=8", "Theta1 must be a positive odd integer"),
    ("ftnsm", "h0=-1,0", "h0 must be >= 0"),
    ("ftnsm", "a1=1,2,3", "a1 must have length 2"),
    ("anftsmc", "sign_convention=inverted", "sign_convention must be one of standard|printed|outside"),
    ("anftsmc", "beta=3", "beta must satisfy 1 < beta < 2"),
    ("anftsmc", "epsilon=abc", "epsilon must be a real number"),
    ("ctc", "form=pid", "form must be one of standard|torque_pd"),
    ("ctc", "Kp=0", "Kp must be positive"),
    ("ftnsm", "uv", "--set expects NAME=VALUE, got 'uv'"),
])
def test_bad_value_is_exit_2_with_message(capsys, controller, item, pattern):
    rc, _, err = run_cli(["simulate", "--controller", controller, "--t-final", "0.01", "--set", item], capsys)
    assert rc == 2
    assert err.startswith("fixedtime simulate: error:")
    assert pattern in err


def test_bad_case_is_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--case", "4"])
    assert exc.value.code == 2
    assert "invalid choice: 4" in capsys.readouterr().err


NOTES_OPTIONS = (
    [("ftnsm", opt, v) for opt, vals in AdaptiveFTNSM.OPTIONS.items() for v in vals]
    + [("ftnsm", "h0", "0.1,0.2")]
    + [("anftsmc", opt, v) for opt, vals in ANFTSMC.OPTIONS.items() for v in vals]
    + [("anftsmc", "epsilon", "0.02")]
    + [("ctc", opt, v) for opt, vals in ComputedTorque.OPTIONS.items() for v in vals]
)


@pytest.mark.parametrize("controller,opt,value", NOTES_OPTIONS, ids=[f"{c}-{o}={v}" for c, o, v in NOTES_OPTIONS])
def test_every_notes_option_accepted(tmp_path, capsys, controller, opt, value):
    out = tmp_path / "r.npz"
    # the implicit law is a sampled one: it runs with --hold zoh (tests/controllers/test_implicit.py)
    hold = ["--hold", "zoh"] if (opt, value) == ("discretization", "implicit") else []
    rc, _, err = run_cli(["simulate", "--controller", controller, "--t-final", "0.02", "--set", f"{opt}={value}",
                          "--out", str(out)] + hold, capsys)
    assert rc == 0, err
    s = Result.load(out).settings
    if opt == "h0":
        assert s["options"]["h0"] == [0.1, 0.2]
    elif opt == "epsilon":
        assert s["gains"]["epsilon"] == 0.02
    else:
        assert s["options"][opt] == value


def test_several_sets_and_gains(tmp_path, capsys):
    out = tmp_path / "r.npz"
    rc, _, err = run_cli(["simulate", "--controller", "ftnsm", "--t-final", "0.02", "--set", "j_coeff=printed",
                          "--set", "Gamma=0.02", "--set", "a1=1.5,1.8", "--out", str(out)], capsys)
    assert rc == 0, err
    s = Result.load(out).settings
    assert s["options"]["j_coeff"] == "printed"
    assert s["gains"]["Gamma"] == 0.02 and s["gains"]["a1"] == [1.5, 1.8]


def test_diverging_run_exit_code_1_and_file_kept(tmp_path, capsys):
    out = tmp_path / "div.npz"
    rc, stdout, _ = run_cli(["simulate", "--controller", "anftsmc", "--set", "sign_convention=printed",
                             "--t-final", "3", "--out", str(out)], capsys)
    assert rc == 1
    assert "status=diverged" in stdout or "status=non-finite" in stdout
    res = Result.load(out)
    assert not res.ok and np.isfinite(res.q).all() and res.t[-1] < 3.0


def test_help_documents_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: fixedtime")
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    helps = {a.dest: a.help for a in sub._choices_actions}
    for name in cli.COMMANDS:
        assert name in out
        assert helps.get(name), f"command {name} has no help line"


def test_simulate_help_lists_options(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for flag in ("--controller", "--case", "--t-final", "--dt", "--hold", "--set", "--out"):
        assert flag in out


def test_no_command_prints_help_and_returns_2(capsys):
    rc, out, _ = run_cli([], capsys)
    assert rc == 2 and "usage: fixedtime" in out


def test_console_script_help():
    proc = subprocess.run([sys.executable, "-m", "fixedtime.cli", "--help"], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0 and "simulate" in proc.stdout
