"""SIGTERM ends every long-running command cleanly, at whatever moment it comes:
exit code 143 within seconds, one line on stderr ("fixedtime CMD: terminated"), no
traceback, no process of its own left running, no temporary file, and no results
folder that looks complete (no MANIFEST.json). Each command runs in a real
subprocess; the signal is sent when a given line of its output appears.

(PostgreSQL storage and a remote Dask scheduler: tests/scaleout/test_scaleout_sigterm.py.)"""

from __future__ import annotations

import sqlite3
import subprocess
import sys

import pytest
from sigterm_helpers import assert_clean_termination, env, terminate_when

from fixedtime._io import MANIFEST_NAME, TEMP_PREFIX

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")]


def _nothing_partial(out):
    assert not (out / MANIFEST_NAME).exists(), "an interrupted folder must not look complete"
    assert not [p for p in out.rglob(f"{TEMP_PREFIX}*")] if out.exists() else True


# --- reproduce --------------------------------------------------------------------------
@pytest.mark.parametrize("moment", [r"^\[1/4\]", r"figure "])
def test_reproduce(tmp_path, moment):
    out = tmp_path / "r"
    r = terminate_when(["reproduce", "--out", out, "--t-final", "0.2"], moment, delay=0.2)
    assert_clean_termination(r, "reproduce")
    _nothing_partial(out)


# --- robustness: in this process, on a process pool, on a local Dask cluster -------------
ROBUSTNESS = ["robustness", "--quick", "--factor", "torque_limit", "--factor", "noise_q"]


@pytest.mark.parametrize("executor,moment,delay", [
    ("none", r"writing to", 0.5),
    ("process", r"s +1/\d+ ", 0.0),     # just after its first result (it used to hang here)
    ("process", r"s +1/\d+ ", 0.7),
    # while the pool starts: a known race, open. A SIGTERM that lands between the spawn of a
    # worker and the write of its preparation data lets the worker die on the closed pipe with
    # multiprocessing's own EOFError traceback (seen in about 1 run in 4); the exit code, the
    # command's one line and the cleanup are right. Holding the signal over the spawn made a
    # pool's shutdown hang more often, so the race stays until that is solved.
    pytest.param("process", r"writing to", 0.0, marks=pytest.mark.xfail(
        strict=False, reason="a worker spawned as SIGTERM lands may print multiprocessing's EOFError")),
    ("dask", r"s +1/\d+ ", 0.0),
    ("ray", r"s +1/\d+ ", 0.0),        # ray.init installs a SIGTERM handler of its own: put back
])
def test_robustness(tmp_path, executor, moment, delay):
    if executor in ("dask", "ray"):
        pytest.importorskip("distributed" if executor == "dask" else "ray")
    out = tmp_path / "rob"
    extra = [] if executor == "none" else ["--workers", "2"]
    r = terminate_when(ROBUSTNESS + ["--out", out, "--executor", executor, *extra], moment, delay=delay)
    assert_clean_termination(r, "robustness", within=20.0 if executor in ("dask", "ray") else 10.0)
    _nothing_partial(out)


@pytest.mark.parametrize("executor", ["process", "dask"])
def test_sigkill_leaves_no_worker(tmp_path, executor):
    """SIGKILL runs no clean-up at all: the workers still end with the command (a pool's
    workers through the kernel's parent-death signal, a local Dask cluster's with it)."""
    import signal

    if executor == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "rob"
    r = terminate_when(ROBUSTNESS + ["--out", out, "--executor", executor, "--workers", "2"], r"s +1/\d+ ",
                       sig=signal.SIGKILL)
    assert r.signalled and r.returncode == -signal.SIGKILL
    assert r.leftover == []
    assert not (out / MANIFEST_NAME).exists()


# --- certify -----------------------------------------------------------------------------
CERTIFY = ["certify", "--samples", "60", "--closed-loop-samples", "60", "--configs", "ctc,ftnsm", "--chunk-size",
           "10", "--t-final", "3", "--no-figures", "--continuous-samples", "0", "--radius-directions", "0"]


@pytest.mark.parametrize("executor,moment", [("process", r"^\[ *1/"), ("none", r"^\[ *2/"),
                                            pytest.param("dask", r"^\[ *1/", marks=pytest.mark.extra("dask"))])
def test_certify(tmp_path, executor, moment):
    out = tmp_path / "c"
    extra = [] if executor == "none" else ["--workers", "2"]
    r = terminate_when(CERTIFY + ["--out", out, "--executor", executor, *extra], moment)
    assert_clean_termination(r, "certify", within=20.0 if executor == "dask" else 10.0)
    _nothing_partial(out)
    # the chunks saved so far are whole: a resume can use them
    for f in (out / "chunks").glob("*"):
        assert not f.name.startswith(TEMP_PREFIX)


# --- tune on SQLite ------------------------------------------------------------------------
TUNE = ["tune", "--controller", "ctc", "--trials", "500", "--ensemble", "4", "--t-final", "2", "--transient", "1"]


def _states(db):
    con = sqlite3.connect(db)
    try:
        return [s for (s,) in con.execute("select state from trials order by number")]
    finally:
        con.close()


@pytest.mark.extra("tune")
@pytest.mark.parametrize("moment,delay", [(r"study 'tune-ctc' in", 0.0), (r"trial +0 ", 0.0), (r"trial +2 ", 0.003)])
def test_tune_sqlite(tmp_path, moment, delay):
    out = tmp_path / "t"
    r = terminate_when(TUNE + ["--out", out], moment, delay=delay)
    assert_clean_termination(r, "tune")
    _nothing_partial(out)
    states = _states(out / "study.db")
    assert "RUNNING" not in states, states  # the interrupted trial is FAIL, so a rerun need not wait for it
    # and the study continues where it stopped
    more = str(states.count("COMPLETE") + 1)
    rerun = subprocess.run([sys.executable, "-m", "fixedtime", *TUNE[:4], more, *TUNE[5:], "--out", str(out)],
                           env=env(), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert _states(out / "study.db").count("COMPLETE") == int(more)


# --- explore -------------------------------------------------------------------------------
def test_explore(tmp_path):
    r = terminate_when(["explore", "--no-browser", "--port", "0", "--t-final", "1"], r"serving http", delay=0.5)
    assert_clean_termination(r, "explore")


# --- bench ---------------------------------------------------------------------------------
@pytest.mark.parametrize("moment", [r"new process|start-up|startup", r"^"])
def test_bench(tmp_path, moment):
    r = terminate_when(["bench", "--quick", "--json", tmp_path / "b.json"], moment, delay=0.2)
    assert_clean_termination(r, "bench")
    assert not (tmp_path / "b.json").exists()


@pytest.mark.extra("tune")
def test_tune_ctrl_c_fails_the_trial_too(tmp_path):
    """Ctrl-C (SIGINT) is held back inside Optuna's bookkeeping like SIGTERM: exit 130,
    "interrupted", and no trial left RUNNING."""
    import signal

    out = tmp_path / "t"
    r = terminate_when(TUNE + ["--out", out], r"trial +1 ", delay=0.003, sig=signal.SIGINT)
    assert r.signalled and r.returncode == 130, r.stderr
    assert r.after == ["fixedtime tune: interrupted"], r.stderr
    assert "Traceback" not in r.stderr and r.leftover == []
    assert "RUNNING" not in _states(out / "study.db")


_FINALIZER_SCRIPT = '''
import signal, time
from fixedtime._workers import install_sigterm_handler, Terminated
install_sigterm_handler()

class Finalized:
    def __del__(self):
        signal.raise_signal(signal.SIGTERM)  # the handler runs here, inside the finalizer

try:
    Finalized()
    for _ in range(300):
        time.sleep(0.01)
    print("not stopped")
except Terminated:
    print("stopped")
'''


def test_a_sigterm_that_lands_in_a_finalizer_still_stops_the_command(tmp_path):
    # test_reproduce[figure] caught it once: SIGTERM came while matplotlib ran a weakref
    # callback, Python printed "Exception ignored in ..." for the handler's Terminated, and
    # reproduce finished with exit 0. The signal is now given back to the main thread.
    script = tmp_path / "finalizer.py"
    script.write_text(_FINALIZER_SCRIPT)
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "stopped" and r.stderr == "", (r.stdout, r.stderr)
