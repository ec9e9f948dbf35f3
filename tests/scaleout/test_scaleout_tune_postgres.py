"""Two ``fixedtime tune`` worker processes on one study in a throwaway PostgreSQL
server: the trial counts add up, no trial is lost or run twice, and the best
value never gets worse."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

TRIALS = 24
LINE = re.compile(r"\[ftnsm\] trial\s+(\d+) \(this worker (\d+), study (\d+)/(\d+)\)\s+score (\S+)\s.*?"
                  r"best (\S+) \(trial (\d+)\)")


def _worker(url, out):
    cmd = [sys.executable, "-m", "fixedtime", "tune", "--controller", "ftnsm", "--trials", str(TRIALS),
           "--storage", url, "--study", "shared", "--out", str(out), "--ensemble", "2", "--t-final", "2",
           "--transient", "1"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=dict(os.environ))


def test_two_tune_workers_share_one_study(postgres_url, tmp_path):
    optuna = pytest.importorskip("optuna")
    outs = [tmp_path / "w0", tmp_path / "w1"]
    procs = [_worker(postgres_url, o) for o in outs]  # started together: both create / load the study
    res = [p.communicate(timeout=900) for p in procs]
    for p, (so, se) in zip(procs, res):
        assert p.returncode == 0, se[-3000:]

    mine = []
    for so, _ in res:
        rows = [LINE.search(line) for line in so.splitlines()]
        rows = [(int(m[1]), int(m[2]), int(m[3]), int(m[4]), float(m[5]), float(m[6])) for m in rows if m]
        mine.append(rows)
        # this worker's own count runs 1, 2, 3, ... (the other worker's trials are not counted as its own)
        assert [r[1] for r in rows] == list(range(1, len(rows) + 1))
        assert all(r[3] == TRIALS for r in rows)
        # the best value it reports never gets worse, and is never worse than the trial just finished
        bests = [r[5] for r in rows]
        assert all(b1 <= b0 for b0, b1 in zip(bests, bests[1:]))
        assert all(r[5] <= r[4] * (1 + 1e-3) for r in rows)
    assert all(len(rows) >= 2 for rows in mine), [len(r) for r in mine]  # both really worked on the study

    study = optuna.load_study(study_name="shared", storage=postgres_url)
    trials = study.get_trials(deepcopy=False)
    states = {t.state for t in trials}
    assert states == {optuna.trial.TrialState.COMPLETE}, states  # nothing running, failed or left waiting
    numbers = [t.number for t in trials]
    assert len(set(numbers)) == len(numbers)
    by_worker = [{r[0] for r in rows} for rows in mine]
    assert not by_worker[0] & by_worker[1]  # no trial run by both workers
    assert by_worker[0] | by_worker[1] == set(numbers)  # no trial lost: each was run and reported by one worker
    assert len(trials) == len(mine[0]) + len(mine[1])  # the counts add up
    assert TRIALS <= len(trials) <= TRIALS + 1  # each worker may start one trial while the other completes the last
    # the study count a line reports covers at least this worker's own trials so far
    assert all(r[2] >= r[1] for rows in mine for r in rows)
    # no gain set evaluated twice
    params = [tuple(sorted(t.params.items())) for t in trials]
    assert len(set(params)) == len(params)
    paper = [t for t in trials if t.user_attrs.get("start") == "paper gains"]
    assert len(paper) == 1 and paper[0].number == 0

    best = min(t.value for t in trials)
    assert study.best_value == best
    # every best a worker reported is the value of a trial of the study
    values = [t.value for t in trials]
    assert all(any(abs(r[5] - v) <= 1e-3 * abs(v) for v in values) for rows in mine for r in rows)
    # each worker's outputs: a best no better than the study's; the worker that finished last has the study's best
    metas = [json.loads((o / "study_ftnsm.json").read_text()) for o in outs]
    assert all(m["best_value"] >= best and m["n_complete"] <= len(trials) for m in metas)
    last = max(range(2), key=lambda i: (outs[i] / "study_ftnsm.json").stat().st_mtime_ns)
    assert metas[last]["best_value"] == best and metas[last]["n_complete"] == len(trials)
    gains = (outs[last] / "best_gains_ftnsm.toml").read_text()
    assert f"trial {study.best_trial.number}" in gains
