"""Gain tuning: search spaces, robust objective, resumable Optuna studies, gains files, comparison."""

from __future__ import annotations

import json

import numpy as np
import pytest

optuna = pytest.importorskip("optuna")

from fixedtime.studies import tuning  # noqa: E402
from fixedtime.cli import main  # noqa: E402
from fixedtime.controllers.factory import CONTROLLERS  # noqa: E402
from fixedtime.controllers.spaces import search_space  # noqa: E402

# tiny objective: 2 runs of 1.5 s, scored over [0.5, 1.5] s
TINY = tuning.ObjectiveSpec(ensemble_size=2, seed=3, t_final=1.5, transient=0.5)


def _odd(v):
    return isinstance(v, int) and v > 0 and v % 2 == 1


# --- search spaces -----------------------------------------------------------------

@pytest.mark.parametrize("name", ["ftnsm", "anftsmc", "ctc"])
def test_every_sampled_gain_set_is_valid(name):
    space = search_space(name)
    cls, gcls = CONTROLLERS[name]
    rng = np.random.default_rng(7)
    for _ in range(1500):
        params = space.sample(rng)
        g = space.gains(params)  # the dataclass validates; must never raise
        assert isinstance(g, gcls)
        # the rules, checked here independently of the dataclass
        if name == "ftnsm":
            for hi, lo in (("Theta1", "Theta2"), ("Theta4", "Theta3"), ("phi1", "phi2")):
                a, b = getattr(g, hi), getattr(g, lo)
                assert _odd(a) and _odd(b) and a > b
            assert 0 < g.varphi < 1 and g.Lambda_c >= 1
            assert min(g.a1 + g.a2) > 0 and g.Gamma > 0 and g.Delta > 0
        elif name == "anftsmc":
            assert 1 < g.beta < 2 and g.alpha > g.beta and g.epsilon > 0
            assert min(g.k) > 0 and min(g.alpha1) > 0 and min(g.alpha2) > 0
        else:
            assert min(g.Kp) > 0 and min(g.Kd) > 0
    # the controller (kernel layout included) builds from the last one
    cls(gains=g).kernel_spec()


@pytest.mark.parametrize("name", ["ftnsm", "anftsmc", "ctc"])
def test_optuna_suggestions_are_valid_and_paper_gains_are_in_the_box(name):
    space = search_space(name)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    for _ in range(200):
        trial = study.ask()
        space.gains(space.suggest(trial))
        study.tell(trial, 0.0)
    paper = CONTROLLERS[name][1]()
    back = space.gains(space.encode(paper))
    n = 2
    if name == "ftnsm":
        for k in ("a1", "a2", "Delta"):
            np.testing.assert_allclose(back.per_joint(k, n), paper.per_joint(k, n))
        for k in ("Theta1", "Theta2", "Theta3", "Theta4", "phi1", "phi2", "Gamma", "alpha5", "varphi"):
            assert getattr(back, k) == getattr(paper, k)
    else:
        np.testing.assert_allclose(back.as_array(n) if name == "anftsmc" else np.concatenate(back.per_joint(n)),
                                   paper.as_array(n) if name == "anftsmc" else np.concatenate(paper.per_joint(n)))


def test_encode_outside_the_box_is_an_error():
    from fixedtime import CTCGains

    with pytest.raises(ValueError, match="Kp1"):
        search_space("ctc").encode(CTCGains(Kp=1e6))
    with pytest.raises(ValueError, match="no search space"):
        search_space("pid")


# --- objective -----------------------------------------------------------------------

def test_score_feasible_is_worst_rms_and_violations_are_penalised():
    lim = tuning.Limits(peak_torque=100.0, chattering=10.0)
    ok = np.array(["ok", "ok", "ok"])
    s, f = tuning.score_runs(np.array([0.1, 0.3, 0.2]), np.array([50, 60, 70.0]), np.array([1, 2, 3.0]), ok, lim)
    assert f and s == 0.3
    s2, f2 = tuning.score_runs(np.array([0.1, 0.3, 0.2]), np.array([50, 160, 70.0]), np.array([1, 2, 3.0]), ok, lim)
    assert not f2 and s2 == pytest.approx(tuning.PENALTY + 0.6 / 3)
    s3, f3 = tuning.score_runs(np.array([0.1, np.inf, 0.2]), np.array([50, np.inf, 70.0]), np.array([1, 2, 3.0]),
                               np.array(["ok", "diverged", "ok"]), lim)
    assert not f3 and s3 > s2 and np.isfinite(s3)


def test_a_gain_set_that_breaks_the_torque_limit_is_penalised_not_crashed():
    ens = tuning.objective_ensemble(TINY)
    big = {"Kp": 5000.0, "Kd": 300.0}  # computed torque: M0 Kp e0 is thousands of N m
    ev = tuning.evaluate("ctc", big, ens, t_final=TINY.t_final, dt=TINY.dt, window=TINY.window,
                         limits=tuning.Limits(peak_torque=300.0))
    assert not ev.feasible and ev.score >= tuning.PENALTY
    assert np.max(ev.peak) > 300.0
    # the same run judged under a limit it respects is scored by its RMS
    ev2 = tuning.evaluate("ctc", big, ens, t_final=TINY.t_final, dt=TINY.dt, window=TINY.window,
                          limits=tuning.Limits(peak_torque=1e7, chattering=1e7))
    assert ev2.feasible and ev2.score == pytest.approx(ev2.worst_rms) and ev2.score < 0.1


def test_ensemble_is_seeded_and_heldout_differs_from_objective():
    a = tuning.objective_ensemble(TINY)
    b = tuning.objective_ensemble(TINY)
    np.testing.assert_array_equal(a.q0, b.q0)
    np.testing.assert_array_equal(a.plant_params, b.plant_params)
    h = tuning.heldout_ensemble(TINY, size=2)
    assert h.seed != a.seed
    assert not np.allclose(h.q0, a.q0) and not np.allclose(h.plant_params, a.plant_params)
    with pytest.raises(ValueError, match="held-out seed"):
        tuning.heldout_ensemble(TINY, size=2, seed=TINY.seed)
    # perturbations stay around the paper's uncertainty: true / nominal in 1.2 +- param_spread
    big = tuning.make_ensemble(200, 1, param_spread=0.2)
    ratio = big.plant_params[:, [0, 1, 4, 5]] / np.array([0.5, 1.5, 5.0, 5.0])
    assert ratio.min() >= 1.0 and ratio.max() <= 1.4 and abs(ratio.mean() - 1.2) < 0.02
    np.testing.assert_allclose(big.plant_params[:, [2, 3, 6]], np.tile([1.0, 0.8, 9.81], (200, 1)))


# --- studies ------------------------------------------------------------------------

def test_tiny_study_end_to_end_writes_its_files(tmp_path):
    lines = []
    r = tuning.tune("ftnsm", trials=3, out=tmp_path, spec=TINY, progress=lines.append)
    assert r.n_complete == 3 and len([ln for ln in lines if "trial" in ln and "score" in ln]) == 3
    for key in ("gains", "study", "history"):
        assert r.files[key].is_file() and r.files[key].stat().st_size > 0
    assert (tmp_path / "study.db").is_file()
    name, gains = tuning.read_gains_toml(r.files["gains"])
    assert name == "ftnsm" and gains == {k: tuple(v) if isinstance(v, list) else v for k, v in r.best_gains.items()}
    # the file drives `fixedtime simulate --gains` (the best gains, not the paper's)
    rc = main(["simulate", "--controller", "ftnsm", "--gains", str(r.files["gains"]), "--t-final", "0.5"])
    assert rc == 0
    # comparison over the folder (only ftnsm tuned): files and a held-out seed != objective seed
    data = tuning.compare(tmp_path, heldout_size=2, progress=None)
    for f in ("comparison.md", "comparison.json", "comparison.png", "SUMMARY.md"):
        assert (tmp_path / f).stat().st_size > 0
    assert data["_settings"]["heldout_seed"] != data["_settings"]["objective"]["seed"]
    assert json.loads((tmp_path / "comparison.json").read_text())["ftnsm/tuned"]["gains"]


def test_resume_continues_the_trial_count_and_never_worsens(tmp_path):
    r1 = tuning.tune("ctc", trials=3, out=tmp_path, spec=TINY, sampler="tpe", progress=None)
    r2 = tuning.tune("ctc", trials=6, out=tmp_path, spec=TINY, sampler="tpe", progress=None)
    assert (r1.n_complete, r2.n_complete) == (3, 6)
    assert r2.best_value <= r1.best_value
    study = optuna.load_study(study_name="tune-ctc", storage=f"sqlite:///{tmp_path / 'study.db'}")
    assert sorted(t.number for t in study.trials) == list(range(6))
    assert study.trials[0].params == search_space("ctc").encode(CTCGains_paper())  # first trial: paper gains
    # already complete: runs nothing
    r3 = tuning.tune("ctc", trials=4, out=tmp_path, spec=TINY, progress=None)
    assert r3.n_complete == 6
    # another objective on the same study is refused, naming what differs
    with pytest.raises(ValueError, match="ensemble_size"):
        tuning.tune("ctc", trials=7, out=tmp_path, spec=tuning.ObjectiveSpec(ensemble_size=3, seed=3, t_final=1.5,
                                                                             transient=0.5), progress=None)


def test_a_joining_worker_waits_until_the_creator_has_queued_the_paper_gains(tmp_path, monkeypatch):
    """The creator is held up between creating the study and queueing the paper's gains; a
    second worker that joins in that gap waits for it instead of drawing trial 0 itself."""
    import threading
    import time

    from fixedtime.studies.tuning import study as study_mod

    url = f"sqlite:///{tmp_path / 'shared.db'}"
    real_enqueue = optuna.Study.enqueue_trial
    held = threading.Event()

    def slow_enqueue(self, *a, **k):
        held.set()
        time.sleep(1.5)
        return real_enqueue(self, *a, **k)

    monkeypatch.setattr(optuna.Study, "enqueue_trial", slow_enqueue)
    results = {}

    def work(key, out):
        results[key] = tuning.tune("ctc", trials=4, out=out, storage=url, study_name="s", spec=TINY, progress=None)

    creator = threading.Thread(target=work, args=("creator", tmp_path / "a"))
    creator.start()
    assert held.wait(60)  # the study exists, its paper gains are not queued yet
    joiner = threading.Thread(target=work, args=("joiner", tmp_path / "b"))
    joiner.start()
    creator.join(300)
    joiner.join(300)
    assert set(results) == {"creator", "joiner"}
    trials = optuna.load_study(study_name="s", storage=url).get_trials(deepcopy=False)
    first = min(trials, key=lambda t: t.number)
    assert first.number == 0 and first.user_attrs.get("start") == "paper gains"
    assert first.params == search_space("ctc").encode(CTCGains_paper())
    assert len([t for t in trials if t.user_attrs.get("start") == "paper gains"]) == 1
    assert study_mod.READY_WAIT_S >= 10  # the wait covers far more than the creator's few writes


def test_a_study_made_outside_fixedtime_is_adopted_and_seeded(tmp_path, monkeypatch):
    from fixedtime.studies.tuning import study as study_mod

    monkeypatch.setattr(study_mod, "READY_WAIT_S", 0.3)
    url = f"sqlite:///{tmp_path / 'study.db'}"
    optuna.create_study(study_name="tune-ctc", storage=url)  # e.g. `optuna create-study`: no settings, no trials
    r = tuning.tune("ctc", trials=2, out=tmp_path, storage=url, spec=TINY, progress=None)
    assert r.n_complete == 2
    st = optuna.load_study(study_name="tune-ctc", storage=url)
    assert st.trials[0].user_attrs.get("start") == "paper gains"
    assert st.user_attrs["controller"] == "ctc" and st.user_attrs["objective"] == TINY.as_stored()


def CTCGains_paper():
    from fixedtime import CTCGains

    return CTCGains()


# --- files and arguments --------------------------------------------------------------

def test_gains_file_errors(tmp_path):
    p = tmp_path / "g.toml"
    p.write_text('controller = "ctc"\nKp = 100.0\n[extra]\nx = 1\n')
    with pytest.raises(ValueError, match="flat table"):
        tuning.read_gains_toml(p)
    p.write_text('controller = "ctc"\nKq = 100.0\n')
    with pytest.raises(ValueError, match="Kq"):
        tuning.read_gains_toml(p)
    p.write_text('Kp = 100.0\n')
    with pytest.raises(ValueError, match="controller"):
        tuning.read_gains_toml(p)
    assert tuning.read_gains_toml(p, "ctc") == ("ctc", {"Kp": 100.0})
    with pytest.raises(FileNotFoundError):
        tuning.read_gains_toml(tmp_path / "missing.toml")
    p.write_text("# nothing here\n")  # an empty file is a mistake, not "the paper's gains"
    for controller in (None, "ctc"):
        with pytest.raises(ValueError, match="is empty"):
            tuning.read_gains_toml(p, controller)
    p.write_text('controller = "ctc"\n')  # the controller alone: its default gains
    assert tuning.read_gains_toml(p) == ("ctc", {})


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="controller"):
        tuning.tune("pid", trials=1, out=tmp_path, spec=TINY)
    with pytest.raises(ValueError, match="trials"):
        tuning.tune("ctc", trials=0, out=tmp_path, spec=TINY)
    with pytest.raises(ValueError, match="sampler"):
        tuning.tune("ctc", trials=1, out=tmp_path, spec=TINY, sampler="grid")
    with pytest.raises(ValueError, match="transient"):
        tuning.ObjectiveSpec(t_final=2.0, transient=3.0)
    with pytest.raises(ValueError, match="peak_torque"):
        tuning.Limits(peak_torque=-1.0)
    assert main(["tune"]) == 2
    assert main(["tune", "--compare", str(tmp_path / "nothing")]) == 2


def test_a_step_that_does_not_divide_the_horizon_is_refused_before_any_trial(tmp_path, capsys, monkeypatch):
    with pytest.raises(ValueError, match=r"t_final \(10.0\) must be a whole number of steps dt \(0.3\)"):
        tuning.ObjectiveSpec(dt=0.3)
    monkeypatch.chdir(tmp_path)
    rc = main(["tune", "--controller", "ctc", "--out", str(tmp_path / "o"), "--dt", "3.5"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert "--t-final (10.0) must be a whole number of steps --dt (3.5)" in err
    assert list(tmp_path.iterdir()) == []


def test_settings_that_fail_on_the_paper_gains_stop_the_study_instead_of_penalising_every_trial(tmp_path,
                                                                                              monkeypatch):
    from fixedtime.studies.tuning import study as study_mod

    calls = []

    def broken(*a, **k):
        calls.append(1)
        raise ValueError("window holds no sample")

    monkeypatch.setattr(study_mod, "evaluate", broken)
    with pytest.raises(ValueError, match="fails on the paper's gains, so every trial would: window holds no sample"):
        tuning.tune("ctc", trials=5, out=tmp_path, spec=TINY, progress=None)
    assert len(calls) == 1  # the first trial (the paper's gains) stopped it


def test_the_verdict_never_says_lower_error_for_the_higher_one():
    """Tuned FTNSM within the limits against a controller whose lower error breaks one:
    FTNSM wins on the limits, and the line says the other's error is the lower one (it
    said '0.536x lower error' of FTNSM's higher error)."""
    from types import SimpleNamespace

    from fixedtime.studies.tuning.compare import _summary
    from fixedtime.studies.tuning.objective import Limits

    def ev(rms, feasible):
        return SimpleNamespace(worst_rms=rms, feasible=feasible, status=np.array(["ok"]), peak=np.array([1.0]),
                               tv=np.array([1.0]), size=1)

    spec = SimpleNamespace(limits=Limits(), ensemble_size=1, seed=0, q0_spread=0.1, param_spread=0.1, t_final=1.0,
                           dt=1e-3, transient=0.5)
    rows = {("ftnsm", k): {"heldout": ev(1.196e-3, True), "case1": ev(1e-3, True)} for k in ("tuned", "paper")}
    rows.update({("anftsmc", k): {"heldout": ev(6.407e-4, False), "case1": ev(2e-3, False)} for k in ("tuned", "paper")})
    metas = {c: {"n_complete": 1} for c in ("ftnsm", "anftsmc")}
    text = _summary(rows, ["ftnsm", "anftsmc"], spec, None, metas, "")
    held = next(line for line in text.splitlines() if line.startswith("- On the held-out"))
    assert "FTNSM beats ANFTSMC within the limits" in held and "lower error)" not in held
    assert "1.87x ANFTSMC's" in held and "only by breaking the limit" in held
    case1 = next(line for line in text.splitlines() if line.startswith("- On the paper case 1"))
    assert "2x lower error" in case1  # FTNSM's 1e-3 against 2e-3: really lower
