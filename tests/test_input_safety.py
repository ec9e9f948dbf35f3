"""Bad input fails cleanly, naming the value and what is allowed; interrupted
writes leave no partial file (issue 7)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import fixedtime as ft
from fixedtime import paper
from fixedtime.cli import main
from fixedtime.simulate import prepare


@pytest.fixture(scope="module")
def s():
    return paper.paper_case(1)


@pytest.fixture(scope="module")
def ctc(s):
    return ft.ComputedTorque(model=s.model)


def _prep(s, ctc, **kw):
    kw.setdefault("t_final", 0.1)
    return prepare(s.plant, ctc, s.reference, **kw)


# (keyword, bad value, exception, words the message must contain)
SIM_CASES = [
    ("noise_q", -1e-3, ValueError, ["noise_q", ">= 0", "-0.001"]),
    ("noise_q", [1e-3, np.nan], ValueError, ["noise_q", "finite", "nan"]),
    ("noise_dq", np.inf, ValueError, ["noise_dq", "finite"]),
    ("noise_dq", [1e-3, 1e-3, 1e-3], ValueError, ["noise_dq", "length 2"]),
    ("noise_q", "loud", TypeError, ["noise_q", "number"]),
    ("torque_limit", 0.0, ValueError, ["torque_limit", "> 0"]),
    ("torque_limit", [10.0, -5.0], ValueError, ["torque_limit", "> 0", "-5.0"]),
    ("torque_limit", [np.nan, 5.0], ValueError, ["torque_limit", "finite"]),
    ("torque_limit", -np.inf, ValueError, ["torque_limit", "> 0"]),
    ("torque_limit", [1.0, 2.0, 3.0], ValueError, ["torque_limit", "length 2"]),
    ("control_period", 1.5e-3, ValueError, ["control_period", "0.0015", "multiple of dt"]),
    ("control_period", 1e-4, ValueError, ["control_period", "multiple of dt"]),
    ("control_period", 0.0, ValueError, ["control_period", "> 0"]),
    ("control_period", np.nan, ValueError, ["control_period", "finite"]),
    ("control_period", "0.01", TypeError, ["control_period", "real number"]),
    ("quantization", -1e-3, ValueError, ["quantization", ">= 0"]),
    ("quantization", np.inf, ValueError, ["quantization", "finite"]),
    ("seed", -1, ValueError, ["seed", "[0, 2**62)", "-1"]),
    ("seed", 1.5, ValueError, ["seed", "integer"]),
    ("seed", 2**70, ValueError, ["seed", "2**62"]),
    ("seed", True, ValueError, ["seed", "integer"]),
    ("anti_windup", "clamp", ValueError, ["anti_windup", "'none'", "'freeze'", "clamp"]),
    ("hold", "foh", ValueError, ["hold", "'stage'", "'zoh'"]),
    ("delay", 2, ValueError, ["delay", "True/False"]),
    ("dt", 0.0, ValueError, ["dt", "> 0"]),
    ("dt", np.nan, ValueError, ["dt", "finite"]),
    ("t_final", 1e-4, ValueError, ["t_final", ">= dt"]),
    ("t_final", 0.1005, ValueError, ["t_final", "whole number of steps"]),
    ("t_final", np.inf, ValueError, ["t_final", "finite"]),
    ("t0", np.nan, ValueError, ["t0", "finite"]),
    ("bound", 0.0, ValueError, ["bound", "> 0"]),
]


@pytest.mark.parametrize("key,value,exc,words", SIM_CASES, ids=[f"{c[0]}={c[1]!r}" for c in SIM_CASES])
def test_prepare_and_simulate_reject_bad_settings(s, ctc, key, value, exc, words):
    with pytest.raises(exc) as info:
        _prep(s, ctc, **{key: value})
    for w in words:
        assert w in str(info.value), (w, str(info.value))
    # simulate and simulate_batch go through the same checks
    with pytest.raises(exc):
        ft.simulate(s.plant, ctc, s.reference, q0=s.q0, **{"t_final": 0.1, key: value})
    with pytest.raises(exc):
        ft.simulate_batch(s.plant, ctc, s.reference, q0=np.zeros((2, 2)), window=None,
                          **{"t_final": 0.1, key: value})


def test_delay_needs_a_sampled_controller(s, ctc):
    with pytest.raises(ValueError, match="delay needs a sampled controller"):
        _prep(s, ctc, delay=True)
    _prep(s, ctc, delay=True, hold="zoh")
    _prep(s, ctc, delay=True, control_period=5e-3)


STATE_CASES = [
    (dict(q0=[np.nan, 0.0]), ValueError, ["q0", "finite"]),
    (dict(q0=[0.0, 0.0, 0.0]), ValueError, ["q0", "length 2"]),
    (dict(q0=[[0.0, 0.0]]), ValueError, ["q0", "length 2"]),
    (dict(q0="up"), TypeError, ["q0", "number"]),
    (dict(q0=[0.0, 0.0], dq0=[np.inf, 0.0]), ValueError, ["dq0", "finite"]),
]


@pytest.mark.parametrize("kw,exc,words", STATE_CASES)
def test_simulate_rejects_bad_initial_states(s, ctc, kw, exc, words):
    with pytest.raises(exc) as info:
        ft.simulate(s.plant, ctc, s.reference, t_final=0.1, **kw)
    for w in words:
        assert w in str(info.value)


def test_simulate_rejects_wrong_objects_and_unknown_keywords(s, ctc):
    with pytest.raises(TypeError, match="plant must be a plant"):
        ft.simulate("arm", ctc, s.reference, q0=s.q0, t_final=0.1)
    with pytest.raises(TypeError, match="controller must be a fixedtime controller"):
        ft.simulate(s.plant, "pid", s.reference, q0=s.q0, t_final=0.1)
    with pytest.raises(TypeError, match="reference must be a fixedtime Reference"):
        ft.simulate(s.plant, ctc, lambda t: t, q0=s.q0, t_final=0.1)
    with pytest.raises(TypeError, match="disturbance must be a fixedtime Disturbance"):
        ft.simulate(s.plant, ctc, s.reference, q0=s.q0, t_final=0.1, disturbance=0.5)
    with pytest.raises(TypeError, match="noise"):
        ft.simulate(s.plant, ctc, s.reference, q0=s.q0, t_final=0.1, noise=0.1)
    arm3 = ft.NLinkPlanarArm.uniform(3)
    with pytest.raises(ValueError, match="reference has 2 degrees of freedom but the plant has 3"):
        ft.simulate(arm3, ft.ComputedTorque(model=arm3), s.reference, q0=np.zeros(3), t_final=0.1)
    ftnsm = ft.AdaptiveFTNSM(model=s.model)
    with pytest.raises(ValueError, match="xc0 must have length 2"):
        ft.simulate(s.plant, ftnsm, s.reference, q0=s.q0, t_final=0.1, xc0=[0.0, 0.0, 0.0])


BATCH_CASES = [
    (dict(q0=[0.0, 0.0]), ["q0", "shape (B, 2)"]),
    (dict(q0=[[np.nan, 0.0], [0.0, 0.0]]), ["q0", "finite"]),
    (dict(q0=np.zeros((0, 2))), ["q0", "at least one run"]),
    (dict(dq0=np.zeros((3, 2))), ["dq0", "shape (2, 2)"]),
    (dict(plant_params=np.zeros((2, 3))), ["plant_params", "shape (2, 7)"]),
    (dict(plant_params=np.full(7, np.nan)), ["plant_params", "finite"]),
    (dict(plant_params=[[0.6, 1.8, 1, 0.8, 6, 6, 9.81], [0.6, -1.8, 1, 0.8, 6, 6, 9.81]]),
     ["plant_params row 1", "m2 must be > 0"]),
    (dict(model_params=-np.ones(7)), ["model_params row 0", "m1 must be > 0"]),
    (dict(gains=np.zeros(3)), ["gains", "shape (2, 4)"]),
    (dict(gains=[np.inf, 1, 1, 1]), ["gains", "finite"]),
    (dict(options=[5]), ["options[0, 0]", "form", "0..1"]),
    (dict(tolerances=(-1.0,)), ["tolerances", "positive"]),
    (dict(window=(1.0,)), ["window", "pair"]),
    (dict(window=(np.nan, 1.0)), ["window start", "finite"]),
    (dict(window=(5.0, 6.0)), ["window", "holds no sample"]),
    (dict(save_every=-1), ["save_every", "non-negative integer"]),
    (dict(chunk_size=0), ["chunk_size", "positive integer"]),
    (dict(sigma_band=0.0), ["sigma_band", "> 0"]),
]


@pytest.mark.parametrize("kw,words", BATCH_CASES, ids=[",".join(c[0]) for c in BATCH_CASES])
def test_simulate_batch_rejects_bad_arrays(s, ctc, kw, words):
    args = dict(q0=np.zeros((2, 2)), t_final=0.1, window=None)
    args.update(kw)
    with pytest.raises(ValueError) as info:
        ft.simulate_batch(s.plant, ctc, s.reference, **args)
    for w in words:
        assert w in str(info.value), (w, str(info.value))


# ---------------------------------------------------------------------------
# controllers, plants, references, disturbances
# ---------------------------------------------------------------------------

def test_controllers_reject_bad_gains_options_and_evaluation_inputs(s, ctc):
    from fixedtime.controllers.factory import make_controller

    with pytest.raises(ValueError, match="Kp must be positive and finite"):
        ft.CTCGains(Kp=-1.0)
    with pytest.raises(ValueError, match="Theta1 must be a positive odd integer, got 8"):
        ft.FTNSMGains(Theta1=8)
    with pytest.raises(ValueError, match="Gamma must be finite, got nan"):
        ft.FTNSMGains(Gamma=np.nan)
    with pytest.raises(ValueError, match="a1 must have length 2"):
        ft.AdaptiveFTNSM(model=s.model, gains=ft.FTNSMGains(a1=(1.0, 2.0, 3.0)))
    with pytest.raises(ValueError, match="h0 must be >= 0"):
        ft.AdaptiveFTNSM(model=s.model, h0=(-1.0, 0.0))
    with pytest.raises(ValueError, match="j_coeff must be one of 'derived', 'printed'"):
        ft.AdaptiveFTNSM(model=s.model, j_coeff="typo")
    with pytest.raises(TypeError, match="model must be a plant"):
        ft.AdaptiveFTNSM(model="arm")
    with pytest.raises(ValueError, match="unknown controller 'pid'; available"):
        make_controller("pid", s.model)
    with pytest.raises(ValueError, match=r"unknown setting\(s\) \['foo'\]"):
        make_controller("ftnsm", s.model, {"foo": 1})
    with pytest.raises(ValueError, match="Gamma must be a real number, got 'abc'"):
        make_controller("ftnsm", s.model, {"Gamma": "abc"})
    ref = s.reference(0.0)
    with pytest.raises(ValueError, match="q must have length 2"):
        ctc.output(0.0, [0.0, 0.0, 0.0], [0.0, 0.0], ref)
    with pytest.raises(ValueError, match="q must be finite"):
        ctc.output(0.0, [np.nan, 0.0], [0.0, 0.0], ref)
    with pytest.raises(ValueError, match="t must be finite"):
        ctc.output(np.inf, [0.0, 0.0], [0.0, 0.0], ref)
    with pytest.raises(ValueError, match="ref must be the triple"):
        ctc.output(0.0, [0.0, 0.0], [0.0, 0.0], ref[:2])
    with pytest.raises(ValueError, match="xc must have length 2"):
        ft.AdaptiveFTNSM(model=s.model).output(0.0, [0.0, 0.0], [0.0, 0.0], ref, xc=[0.0])


def test_plants_reject_bad_parameters_and_states(s):
    with pytest.raises(ValueError, match="TwoLinkParams.m1 must be > 0, got -1.0"):
        ft.TwoLinkParams(m1=-1.0)
    with pytest.raises(ValueError, match="TwoLinkParams.J1 must be finite"):
        ft.TwoLinkParams(J1=np.nan)
    with pytest.raises(ValueError, match=r"unknown TwoLinkParams field\(s\) \['mass_scale'\]"):
        s.plant.scaled(mass_scale=2.0)  # (mass= scales both link masses, as on the other plants)
    with pytest.raises(TypeError, match="scale factor of m1 must be a real number"):
        s.plant.scaled(m1="double")
    with pytest.raises(ValueError, match="scale factor of m2 must be finite"):
        s.plant.scaled(m2=np.inf)
    with pytest.raises(ValueError, match="scale factor of J1 must be >= 0"):
        s.plant.scaled(J1=-1.0)
    with pytest.raises(ValueError, match="q must have shape"):
        s.plant.mass_matrix([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="q must be finite"):
        s.plant.mass_matrix([np.nan, 0.0])
    with pytest.raises(ValueError, match="tau must be finite"):
        s.plant.forward_dynamics([0.0, 0.0], [0.0, 0.0], [np.inf, 0.0])
    with pytest.raises(ValueError, match="ddq must be finite"):
        s.plant.inverse_dynamics([0.0, 0.0], [0.0, 0.0], [np.nan, 0.0])
    with pytest.raises(ValueError, match="masses must be > 0"):
        ft.NLinkPlanarArm((-1.0, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"n \(number of links\) must be a positive integer"):
        ft.NLinkPlanarArm.uniform(2.5)
    with pytest.raises(ValueError, match="mass factor must be > 0"):
        ft.NLinkPlanarArm.uniform(2).scaled(mass=0.0)


def test_references_and_disturbances_reject_non_finite_inputs():
    with pytest.raises(ValueError, match="t must be finite"):
        ft.PaperReference().evaluate(np.array([0.0, np.nan]))
    with pytest.raises(ValueError, match="t must be finite"):
        ft.PaperReference()(np.inf)
    with pytest.raises(ValueError, match="t must be finite"):
        ft.SinusoidReference(offset=(0.0, 0.0)).evaluate(np.array([np.nan]))
    with pytest.raises(ValueError, match="q must be finite"):
        ft.ConstantReference((np.nan, 0.0))
    with pytest.raises(ValueError, match="amplitude must be finite"):
        ft.SinusoidReference(offset=(0.0, 0.0), amplitude=np.nan)
    with pytest.raises(ValueError, match="duration must be > 0"):
        ft.QuinticReference(q_start=(0.0, 0.0), q_end=(1.0, 1.0), duration=-1.0)
    with pytest.raises(ValueError, match="t must be finite"):
        ft.PaperDisturbance().evaluate(np.array([np.inf]))
    with pytest.raises(ValueError, match="ScaledDisturbance.scale must be finite"):
        ft.ScaledDisturbance(ft.PaperDisturbance(), np.nan)
    with pytest.raises(TypeError, match="ScaledDisturbance.base must be a Disturbance"):
        ft.ScaledDisturbance("paper", 2.0)
    with pytest.raises(ValueError, match="non-finite"):
        ft.CallableDisturbance(lambda t: np.array([np.nan, 0.0]), 2).evaluate(np.array([0.0]))
    with pytest.raises(ValueError, match="case must be one of"):
        paper.paper_case(4)


def test_scenario_key_of_the_wrong_type_is_named(tmp_path):
    from fixedtime.scenarios import load_scenario

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\ntitle = "t"\n[defaults]\ncase = 1\nt_final = 0.1\n'
                   '[[runs]]\nid = "a"\ncontroller = "ctc"\nnoise_q = "loud"\n')
    with pytest.raises(ValueError) as info:
        load_scenario(bad)
    msg = str(info.value)
    assert "noise_q" in msg and "loud" in msg and "number" in msg
    bad.write_text('name = "bad"\ntitle = "t"\n[[runs]]\nid = "a"\ncontroller = "ctc"\ntorque_limit = -3.0\n')
    with pytest.raises(ValueError, match="torque_limit must be > 0"):
        load_scenario(bad)


# ---------------------------------------------------------------------------
# CLI
# ---------------------------------------------------------------------------

CLI_CASES = [
    (["--noise-q", "-1"], ["--noise-q", ">= 0", "-1"]),
    (["--noise-dq", "nan"], ["--noise-dq", ">= 0"]),
    (["--noise-q", "1e-3,x"], ["--noise-q", "comma-separated numbers"]),
    (["--torque-limit", "0"], ["--torque-limit", "> 0"]),
    (["--torque-limit", "5,-5"], ["--torque-limit", "> 0"]),
    (["--quantization", "-0.1"], ["--quantization", ">= 0"]),
    (["--control-period", "0.0015"], ["--control-period", "whole multiple of --dt", "0.002"]),
    (["--control-period", "0"], ["--control-period", "> 0"]),
    (["--delay"], ["--delay", "--control-period"]),
    (["--seed", "-3"], ["--seed", "non-negative"]),
    (["--scale", "m2"], ["--scale", "NAME=FACTOR"]),
    (["--scale", "mass=2"], ["--scale", "unknown parameter", "m1, m2"]),
    (["--scale", "m2=-2"], ["--scale m2", "> 0"]),
    (["--torque-limit", "30", "--noise-q", "1e-3", "--noise-q", "inf"], ["--noise-q", ">= 0"]),
    (["--scenario", "section_4_1", "--noise-q", "1e-3"], ["--noise-q", "cannot be combined with --scenario"]),
    (["--t-final", "nan"], ["--t-final", "finite"]),  # the CLI names its flags, not the fields
    (["--dt", "-1"], ["dt", "> 0"]),
    (["--set", "Gamma"], ["--set", "NAME=VALUE"]),
]


@pytest.mark.parametrize("argv,words", CLI_CASES, ids=[" ".join(c[0]) for c in CLI_CASES])
def test_simulate_cli_rejects_bad_flags_with_exit_2(argv, words, capsys):
    assert main(["simulate", "--t-final", "0.1"] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("fixedtime simulate: error:")
    for w in words:
        assert w in err, (w, err)


def test_simulate_cli_applies_the_robustness_flags(tmp_path):
    out = tmp_path / "r.npz"
    assert main(["simulate", "--controller", "ctc", "--t-final", "0.5", "--torque-limit", "20,9",
                 "--noise-q", "1e-3", "--noise-dq", "1e-2,2e-2", "--quantization", "1e-4", "--seed", "9",
                 "--control-period", "0.005", "--delay", "--anti-windup", "freeze", "--scale", "m2=2",
                 "--out", str(out)]) == 0
    r = ft.Result.load(out)
    st = r.settings
    assert st["torque_limit"] == [20.0, 9.0] and st["noise_q"] == [1e-3, 1e-3]
    assert st["noise_dq"] == [1e-2, 2e-2] and st["quantization"] == 1e-4 and st["seed"] == 9
    assert st["control_period"] == pytest.approx(0.005) and st["delay"] is True
    assert st["anti_windup"] == "freeze" and "m2=3.0" in st["plant"]
    assert (np.abs(r.tau) <= [20.0, 9.0]).all()


def test_cli_unwritable_output_fails_before_simulating(tmp_path, capsys, monkeypatch):
    import fixedtime.commands.simulate as cmd

    monkeypatch.setattr(cmd, "simulate", lambda *a, **k: pytest.fail("simulated before the check"))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["simulate", "--t-final", "0.1", "--out", str(blocker / "sub" / "r.npz")]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err


def test_robustness_cli_rejects_bad_seeds(tmp_path, capsys):
    assert main(["robustness", "--quick", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert "--seeds must be a positive integer" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# atomic writes
# ---------------------------------------------------------------------------

def _result(s, ctc):
    return ft.simulate(s.plant, ctc, s.reference, q0=s.q0, t_final=0.05)


def test_interrupted_save_leaves_no_partial_file(s, ctc, tmp_path, monkeypatch):
    res = _result(s, ctc)
    target = tmp_path / "run.npz"
    real = np.savez

    def half_then_fail(fh, **arrays):
        real(fh, **arrays)  # the bytes really reach the temporary file ...
        fh.flush()
        assert os.path.getsize(fh.name) > 1000
        raise KeyboardInterrupt  # ... and then the write is interrupted

    monkeypatch.setattr(np, "savez", half_then_fail)
    with pytest.raises(KeyboardInterrupt):
        res.save(target)
    assert list(tmp_path.iterdir()) == []
    # an existing file survives an interrupted overwrite intact
    monkeypatch.setattr(np, "savez", real)
    res.save(target)
    before = target.read_bytes()
    monkeypatch.setattr(np, "savez", half_then_fail)
    with pytest.raises(KeyboardInterrupt):
        _result(s, ft.ComputedTorque(model=s.model, gains=ft.CTCGains(Kp=50.0))).save(target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]
    np.testing.assert_array_equal(ft.Result.load(target).q, res.q)


def test_interrupted_text_write_leaves_no_partial_file(tmp_path, monkeypatch):
    from pathlib import Path

    from fixedtime._io import write_text

    real = Path.write_text

    def partial(self, text, *a, **k):
        real(self, text[: len(text) // 2])
        raise OSError("disk full")

    monkeypatch.setattr(Path, "write_text", partial)
    with pytest.raises(OSError, match="disk full"):
        write_text(tmp_path / "ROBUSTNESS.md", "x" * 1000)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("make", [lambda: ft.CTCGains(Kd="x"), lambda: ft.ANFTSMCGains(k="x"),
                                  lambda: ft.FTNSMGains(Delta="x")], ids=["ctc-Kd", "anftsmc-k", "ftnsm-Delta"])
def test_per_joint_gain_of_the_wrong_type_names_the_gain(make):
    with pytest.raises(ValueError, match=r"gain (Kd|k|Delta) must be a number"):
        make()
