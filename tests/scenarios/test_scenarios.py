"""Scenario files: the bundled ones load, bad ones fail naming the file and key,
a scenario run equals the same run through simulate()."""

import numpy as np
import pytest

from fixedtime import cli, paper, simulate
from fixedtime.controllers.factory import make_controller
from fixedtime.results import Result
from fixedtime.scenarios import bundled_scenarios, load_scenario

GOOD = """
name = "tiny"
title = "a short test scenario"
[defaults]
case = 2
t_final = 0.05
controller = "ftnsm"
settings = { Gamma = 0.02 }
[[runs]]
id = "a"
label = "FTNSM printed j"
settings = { j_coeff = "printed" }
[[runs]]
id = "b"
settings = { Gamma = 0.05 }
q0 = [0.3, 0.1]
hold = "zoh"
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_bundled_scenarios_load():
    names = bundled_scenarios()
    assert {"section_4_1", "section_4_2", "printed_readings"} <= set(names)
    s41 = load_scenario("section_4_1")
    assert [r.controller for r in s41.runs] == ["ctc", "anftsmc", "ftnsm"]
    assert all(r.case == 1 and r.sim["t_final"] == 30.0 for r in s41.runs)
    s42 = load_scenario(names["section_4_2"])
    assert [r.case for r in s42.runs] == [1, 2, 3]
    pr = load_scenario("printed_readings")
    assert pr.run("ftnsm_jprinted").settings == {"j_coeff": "printed"}
    assert pr.run("anftsmc_printed").settings == {"sign_convention": "printed"}


def test_defaults_merge_and_run_equals_simulate(tmp_path):
    s = load_scenario(write(tmp_path, GOOD))
    a, b = s.runs
    assert a.settings == {"Gamma": 0.02, "j_coeff": "printed"} and a.case == 2 and a.label == "FTNSM printed j"
    assert b.controller == "ftnsm" and b.settings == {"Gamma": 0.05} and b.sim["hold"] == "zoh"
    # settings of [defaults] reach every run: a CTC run inheriting Gamma is an error naming it
    bad = GOOD.replace('[[runs]]\nid = "b"', '[[runs]]\nid = "b"\ncontroller = "ctc"')
    with pytest.raises(ValueError, match="Gamma"):
        load_scenario(write(tmp_path, bad, "bad.toml"))
    res = a.run()
    setup = paper.paper_case(2)
    ctrl = make_controller("ftnsm", setup.model, {"Gamma": 0.02, "j_coeff": "printed"})
    ref = simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, t_final=0.05, dt=1e-3,
                   disturbance=setup.disturbance)
    np.testing.assert_array_equal(res.q, ref.q)
    np.testing.assert_array_equal(res.tau, ref.tau)


@pytest.mark.parametrize("text, key", [
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\ntfinal = 2.0\n', "tfinal"),
    ('[defaults]\nhorizon = 3\n[[runs]]\nid = "x"\ncontroller = "ctc"\n', "horizon"),
    ('colour = "red"\n[[runs]]\nid = "x"\ncontroller = "ctc"\n', "colour"),
    ('[[runs]]\nid = "x"\ncontroller = "ftnsm"\nsettings = { j_cof = "printed" }\n', "j_cof"),
])
def test_unknown_key_names_file_and_key(tmp_path, text, key):
    p = write(tmp_path, text)
    with pytest.raises(ValueError) as exc:
        load_scenario(p)
    msg = str(exc.value)
    assert str(p) in msg and key in msg


@pytest.mark.parametrize("text, key", [
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\nt_final = "long"\n', "t_final"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\ncase = 1.5\n', "case"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\ndelay = 1\n', "delay"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\nq0 = ["a", "b"]\n', "q0"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\nsettings = 3\n', "settings"),
    ('[[runs]]\nid = "x"\ncontroller = "pid"\n', "controller"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\ncase = 7\n', "case"),
    ('[[runs]]\nid = "x"\ncontroller = "ftnsm"\nsettings = { uv = "quadratic" }\n', "uv"),
    ('[[runs]]\nid = "x"\ncontroller = "ctc"\nhold = "foh"\n', "hold"),
])
def test_wrong_type_or_value_names_file_and_key(tmp_path, text, key):
    p = write(tmp_path, text)
    with pytest.raises(ValueError) as exc:
        load_scenario(p)
    assert str(p) in str(exc.value) and key in str(exc.value)


def test_structural_errors(tmp_path):
    for text, word in [('name = "x"\n', "runs"), ('[[runs]]\ncontroller = "ctc"\n', "id"),
                       ('[[runs]]\nid = "x"\n', "controller"),
                       ('[[runs]]\nid = "x"\ncontroller = "ctc"\n[[runs]]\nid = "x"\ncontroller = "ctc"\n', "duplicate"),
                       ('[[runs]]\nid = "x"\ncontroller = "ctc"\nt_final = 0.0105\ndt = 0.001\n', "t_final"),
                       ("this is = = not toml", "TOML")]:
        p = write(tmp_path, text)
        with pytest.raises(ValueError, match=word) as exc:
            load_scenario(p)
        assert str(p) in str(exc.value)


def test_missing_file_is_named(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError) as exc:
        load_scenario(missing)
    assert "nope.toml" in str(exc.value) and "section_4_1" in str(exc.value)


def test_cli_simulate_scenario(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    out = tmp_path / "out"
    assert cli.main(["simulate", "--scenario", str(p), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "tiny/a" in text and "tiny/b" in text
    r = Result.load(out / "b.npz")
    assert r.q[0].tolist() == [0.3, 0.1] and r.t[-1] == pytest.approx(0.05)
    assert cli.main(["simulate", "--scenario", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err
    assert cli.main(["simulate", "--scenario", str(p), "--set", "Gamma=1"]) == 2
