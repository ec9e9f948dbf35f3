"""All or nothing on disk, and no silent surprises.

* export-c writes into a staging folder and moves the files into --out only once every
  one is ready: a target name taken by a folder leaves --out as it was;
* several files written together (``_io.atomic_paths``) land together or not at all;
* certify refuses an invalid --radius-set combination before its first chunk;
* a CSV of ``simulate --out run.csv`` carries the run's status and settings;
* an unwritable path is named as given, never by a temporary name;
* ``BatchResult.to_pandas`` refuses a per-run column that would replace its own;
* ``Result`` checks that its arrays agree;
* a gain written as a TOML string, ``--case`` with ``--robot`` and
  ``export-c --anti-windup freeze`` without a limit are errors.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

from fixedtime._io import STAGE_PREFIX, TEMP_PREFIX, OutputPathError, atomic_paths, staged_folder
from fixedtime.cli import main


def _listing(folder):
    return sorted((p.relative_to(folder).as_posix(), p.is_dir(), p.read_bytes() if p.is_file() else b"")
                  for p in folder.rglob("*"))


# --- export-c -----------------------------------------------------------------------------
@pytest.mark.parametrize("blocked", ["ft_export.h", "ft.h", "Makefile"])
def test_export_c_writes_nothing_when_one_target_is_a_folder(tmp_path, capsys, blocked):
    out = tmp_path / "c"
    out.mkdir()
    (out / blocked).mkdir()
    (out / "notes.txt").write_text("mine")
    (out / "ft_ctc.c").write_text("an older export")
    before = _listing(out)
    assert main(["export-c", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert blocked in err and "existing folder" in err and "nothing was written" in err, err
    assert TEMP_PREFIX not in err
    assert _listing(out) == before  # not one file replaced or added
    assert not [p for p in tmp_path.rglob(f"{TEMP_PREFIX}*")]


def test_export_c_into_a_new_folder_arrives_whole(tmp_path, capsys):
    out = tmp_path / "a" / "b"
    assert main(["export-c", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"ft.h", "ft_export.h", "Makefile", "example.c"} <= names and len(names) >= 10
    assert not any(n.startswith(TEMP_PREFIX) for n in names)
    assert not [p for p in tmp_path.rglob(f"{STAGE_PREFIX}*")]
    mode = out.stat().st_mode & 0o777
    assert mode == 0o777 & ~_umask()  # the folder gets a plain mkdir's permissions, not mkdtemp's 0700


def _umask():
    m = os.umask(0)
    os.umask(m)
    return m


def test_export_c_replaces_its_own_files_and_keeps_others(tmp_path):
    out = tmp_path / "c"
    out.mkdir()
    (out / "ft_export.h").write_text("old")
    (out / "notes.txt").write_text("mine")
    assert main(["export-c", "--out", str(out)]) == 0
    assert (out / "ft_export.h").read_text() != "old" and (out / "notes.txt").read_text() == "mine"


def test_staged_folder_leaves_nothing_on_an_error_and_clears_a_killed_stage(tmp_path):
    out = tmp_path / "new"
    with pytest.raises(RuntimeError):
        with staged_folder(out) as stage:
            (stage / "a.txt").write_text("a")
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []
    old = tmp_path / f"{STAGE_PREFIX}new.killed"
    old.mkdir()
    (old / "x").write_text("left by a kill")
    t = time.time() - 120
    os.utime(old, (t, t))
    with staged_folder(out) as stage:
        (stage / "a.txt").write_text("a")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"] and (out / "a.txt").read_text() == "a"


def test_atomic_paths_write_both_or_neither(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.md"
    b.mkdir()  # the second target cannot take a file
    with pytest.raises(OutputPathError, match="b.md.*existing folder"):
        with atomic_paths([a, b]) as (ta, tb):
            ta.write_text("A")
            tb.write_text("B")
    assert not a.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(TEMP_PREFIX)]
    b.rmdir()
    with atomic_paths([a, b]) as (ta, tb):
        ta.write_text("A")
        tb.write_text("B")
    assert a.read_text() == "A" and b.read_text() == "B"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only folder")
def test_an_unwritable_path_is_named_as_given(tmp_path):
    from fixedtime import paper, simulate
    from fixedtime.controllers.factory import make_controller
    from fixedtime.interop import write_csv

    s = paper.paper_case(1)
    res = simulate(s.plant, make_controller("ctc", s.model, {}), s.reference, q0=s.q0, dq0=s.dq0, t_final=0.01)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(PermissionError) as e:
            write_csv(res, ro / "run.csv")
        assert "run.csv" in str(e.value) and TEMP_PREFIX not in str(e.value)
    finally:
        ro.chmod(0o700)


def test_the_temporary_name_never_reaches_the_message(tmp_path, monkeypatch):
    """Whoever runs it (root included): the error of a temporary file that cannot be made
    names the target."""
    import tempfile

    from fixedtime._io import write_text

    def refuse(*a, **k):
        raise PermissionError(13, "Permission denied", str(tmp_path / f"{TEMP_PREFIX}run.csv.abc.csv"))

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(PermissionError) as e:
        write_text(tmp_path / "run.csv", "x")
    assert "run.csv" in str(e.value) and TEMP_PREFIX not in str(e.value)
    assert e.value.filename == str(tmp_path / "run.csv")


# --- certify: an invalid radius setting before the first chunk ------------------------------
def test_certify_refuses_implicit_with_the_paper_stage_hold_before_any_chunk(tmp_path, capsys):
    out = tmp_path / "c"
    rc = main(["certify", "--out", str(out), "--samples", "4", "--radius-set", "discretization=implicit",
               "--executor", "none"])
    captured = capsys.readouterr()
    assert rc == 2
    assert "--radius-set" in captured.err and "'paper'" in captured.err and "--radius-steps" in captured.err
    assert "[  1/" not in captured.err + captured.out and not out.exists()


def test_certify_accepts_implicit_on_a_sampled_ladder(tmp_path):
    from fixedtime.studies.certify import CertifySettings

    s = CertifySettings(samples=4, closed_loop_samples=4, radius_steps=(1e-3, 1e-4), radius_controller_settings={"discretization":
                                                                                             "implicit"})
    assert dict(s.radius_controller_settings) == {"discretization": "implicit"}
    with pytest.raises(ValueError, match="radius_steps holds 'paper'"):
        CertifySettings(samples=4, closed_loop_samples=4, radius_steps=(1e-3, "paper"),
                        radius_controller_settings={"discretization": "implicit"})
    # no radius search: nothing to refuse
    CertifySettings(samples=4, closed_loop_samples=4, radius_directions=0,
                    radius_controller_settings={"discretization": "implicit"})


# --- simulate --out run.csv carries the status ------------------------------------------------
def test_a_diverged_run_csv_says_so(tmp_path):
    pd = pytest.importorskip("pandas")
    from fixedtime.interop import read_csv_comments

    out = tmp_path / "run.csv"
    # a bound so low that the run stops at once: status diverged, a short file
    assert main(["simulate", "--controller", "ctc", "--t-final", "1", "--bound", "0.5", "--out", str(out)]) == 1
    meta = read_csv_comments(out)
    assert meta["result"]["status"] == "diverged" and meta["result"]["t_stop"] < 1.0
    assert meta["settings"]["bound"] == 0.5
    df = pd.read_csv(out, comment="#")
    assert list(df.columns[:3]) == ["t", "q1", "q2"] and len(df) >= 1
    ok = tmp_path / "ok.csv"
    assert main(["simulate", "--controller", "ctc", "--t-final", "0.05", "--out", str(ok)]) == 0
    assert read_csv_comments(ok)["result"]["status"] == "ok"


# --- BatchResult.to_pandas, Result ---------------------------------------------------------------
@pytest.fixture(scope="module")
def batch():
    import fixedtime as ft
    from fixedtime.controllers.factory import make_controller

    s = ft.paper_case(1)
    Q0 = np.array([s.q0, s.q0 + 0.1])
    return ft.simulate_batch(s.plant, make_controller("ctc", s.model, {}), s.reference, q0=Q0, t_final=0.05,
                            window=(0.0, 0.05)), Q0


@pytest.mark.extra("pandas")
@pytest.mark.parametrize("column", ["status", "t_stop", "rms_error", "dt"])
def test_to_pandas_refuses_to_replace_its_own_columns(batch, column):
    b, _ = batch
    B = b.size
    value = np.zeros((B, 2)) if column == "rms_error" else np.array(["x"] * B)
    with pytest.raises(ValueError, match=f"would replace the batch's own column '{column}"):
        b.to_pandas(**{column: value})


@pytest.mark.extra("pandas")
def test_to_pandas_still_adds_new_columns(batch):
    b, Q0 = batch
    df = b.to_pandas(q0=Q0, label=np.array(["a", "b"]))
    assert list(df["label"]) == ["a", "b"] and df["q01"].tolist() == Q0[:, 0].tolist()
    assert (df["status"] == "ok").all()


@pytest.mark.parametrize("change,words", [
    (dict(tau=np.zeros((4, 2))), "tau must have shape (5, 2)"),
    (dict(q=np.zeros(5)), "q must have shape (5, n)"),
    (dict(controller_state=np.zeros((3, 1))), "controller_state must have shape (5, nx)"),
    (dict(t=np.zeros((5, 1))), "t must be a non-empty 1-D array"),
    (dict(sigma_norm=np.zeros(4)), "sigma_norm must have shape (5,)"),
])
def test_result_checks_its_shapes(change, words):
    from fixedtime import Result

    N = 5
    base = dict(t=np.linspace(0, 1, N), q=np.zeros((N, 2)), dq=np.zeros((N, 2)), q_ref=np.zeros((N, 2)),
                dq_ref=np.zeros((N, 2)), tau=np.zeros((N, 2)), controller_state=np.zeros((N, 1)))
    Result(**base)  # consistent: fine
    with pytest.raises(ValueError) as e:
        Result(**{**base, **change})
    assert words in str(e.value), str(e.value)


# --- strings, flags -------------------------------------------------------------------------------
@pytest.mark.parametrize("command", [["export-c", "--out", "{tmp}/c"], ["simulate", "--t-final", "0.01"]])
@pytest.mark.parametrize("line", ['Gamma = "0.02"', 'a1 = ["1.6", 1.7]'])
def test_a_gain_in_quotes_is_refused(tmp_path, capsys, command, line):
    g = tmp_path / "g.toml"
    g.write_text(f'controller = "ftnsm"\n{line}\n')
    argv = [a.format(tmp=tmp_path) for a in command] + ["--gains", str(g)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is text (in quotes)" in err and line.split(" =")[0] in err, err
    assert not (tmp_path / "c").exists()


def test_an_option_in_quotes_is_still_text(tmp_path):
    from fixedtime.controllers.gains_file import read_gains_toml

    g = tmp_path / "g.toml"
    g.write_text('controller = "ftnsm"\nj_coeff = "printed"\nGamma = 0.02\n')
    assert read_gains_toml(g) == ("ftnsm", {"j_coeff": "printed", "Gamma": 0.02})


def test_case_with_robot_is_refused_like_scale(capsys):
    pytest.importorskip("pinocchio")
    assert main(["simulate", "--robot", "panda", "--case", "2", "--t-final", "0.01"]) == 2
    assert "--case applies to the paper's arm only" in capsys.readouterr().err
    assert main(["simulate", "--robot", "panda", "--scale", "m2=1.5", "--t-final", "0.01"]) == 2
    assert "--scale" in capsys.readouterr().err


def test_export_c_freeze_needs_a_torque_limit(tmp_path, capsys):
    assert main(["export-c", "--anti-windup", "freeze", "--out", str(tmp_path / "c")]) == 2
    assert "--anti-windup freeze needs --torque-limit" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    assert main(["export-c", "--anti-windup", "freeze", "--torque-limit", "inf", "--out", str(tmp_path / "c")]) == 0


# --- certify's estimate of the time left ------------------------------------------------------
def test_certify_estimates_the_time_left_from_the_work_of_each_phase():
    """The estimate weighs each chunk by its runs x RK4 steps: after the cheap reduced chunks
    it does not say ~0 s while the radius ladder's fine rungs are still to run."""
    from fixedtime.studies.certify import CertifySettings
    from fixedtime.studies.certify.study import _WorkClock, chunk_work

    s = CertifySettings(samples=100, closed_loop_samples=100, radius_directions=4, radius_steps=(1e-3, 1e-5),
                        radius_iters=8, radius_t_final=2.0)
    closed = chunk_work(dict(kind="closed", a=0, b=50), s)
    assert closed == 50 * 25.0 / 1e-3
    coarse = chunk_work(dict(kind="radius", step=1e-3, a=0, b=4), s)
    fine = chunk_work(dict(kind="radius", step=1e-5, a=0, b=4), s)
    assert fine == pytest.approx(100 * coarse) and coarse == pytest.approx(4 * 8 * 2.0 / 1e-3)
    assert chunk_work(dict(kind="radius", step="paper", a=0, b=4), s) == pytest.approx(coarse)  # RK4 at dt
    assert chunk_work(dict(kind="reduced", a=0, b=100), s) < 2 * closed
    clock = _WorkClock(2 * closed + coarse + fine)
    clock.t0 = time.perf_counter() - 10.0  # 10 s spent on the two closed-loop chunks
    clock.did(2 * closed)
    # by chunk count, 2 of 4 chunks done in 10 s would leave 10 s; by work about 26 s (the fine rung)
    assert clock.left() == pytest.approx(10.0 * (coarse + fine) / (2 * closed), rel=0.05)
    clock.skip(coarse)  # a reused chunk is no longer left and took no time
    assert clock.left() == pytest.approx(10.0 * fine / (2 * closed), rel=0.05)


def test_the_cli_progress_line_shows_that_estimate(capsys):
    from fixedtime.commands.certify import _progress

    _progress(2, 4, "closed ctc runs 0-9", 10.0, left=123.0)
    assert "~  123 s left" in capsys.readouterr().err
    _progress(2, 4, "closed ctc runs 0-9", 10.0)  # a caller without the estimate: by count
    assert "~   10 s left" in capsys.readouterr().err


def test_a_resumed_run_prints_no_nan_before_its_first_computed_chunk(capsys):
    """A resumed certify whose first chunks are all reused has no rate yet: its progress
    line says so instead of '~ nan s left', and the library's estimate is None, not nan."""
    from fixedtime.commands.certify import _progress
    from fixedtime.studies.certify.study import _WorkClock

    clock = _WorkClock(100.0)
    clock.start()
    clock.skip(40.0)
    assert clock.left() is None
    _progress(4, 10, "closed ctc runs 0-9", 0.0, left=clock.left())
    _progress(0, 10, "closed ctc runs 0-9", 0.0)  # a caller without the estimate, nothing done yet
    _progress(10, 10, "dt/10 re-run of 0 failed ctc runs", 0.0, left=clock.left())  # the last line of a resume
    err = capsys.readouterr().err
    assert "nan" not in err.lower() and err.count("time left: after the first chunk") == 2
    assert err.splitlines()[-1].endswith("(   0.0 s elapsed, all done)")
