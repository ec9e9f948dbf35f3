"""SIGTERM of ``tune`` on a PostgreSQL study, at several moments of a trial: exit 143 with
one line, and the trial it interrupted is FAIL in the database (a RUNNING one would make a
rerun wait out the heartbeat's grace period); the rerun then completes the study."""

from __future__ import annotations

import subprocess
import sys

import pytest
from sigterm_helpers import assert_clean_termination, env, terminate_when

pytestmark = [pytest.mark.slow, pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")]

# ftnsm trials of a 6-run ensemble take a few tenths of a second: the signal lands inside one
TUNE = ["tune", "--controller", "ftnsm", "--ensemble", "6", "--t-final", "3", "--transient", "1", "--study"]


@pytest.mark.parametrize("name,moment,delay", [("early", r"study 'early' in", 0.0),
                                               ("mid", r"trial +1 ", 0.05),
                                               ("late", r"trial +3 ", 0.2)])
def test_tune_on_postgresql(postgres_url, tmp_path, name, moment, delay):
    optuna = pytest.importorskip("optuna")
    argv = TUNE + [name, "--storage", postgres_url, "--out", tmp_path / "t"]
    r = terminate_when(argv + ["--trials", "400"], moment, delay=delay)
    assert_clean_termination(r, "tune")
    assert "UnboundLocalError" not in r.stderr
    study = optuna.load_study(study_name=name, storage=postgres_url)
    states = [t.state.name for t in study.get_trials(deepcopy=False)]
    assert "RUNNING" not in states, states
    done = states.count("COMPLETE")
    rerun = subprocess.run([sys.executable, "-m", "fixedtime", *map(str, argv), "--trials", str(done + 1)],
                           env=env(), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    states = [t.state.name for t in optuna.load_study(study_name=name, storage=postgres_url).get_trials()]
    assert states.count("COMPLETE") == done + 1 and "RUNNING" not in states
