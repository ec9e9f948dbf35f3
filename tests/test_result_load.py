"""Result.load checks what it reads: every kind of broken file is one
ValueError naming the file and the problem (issue 14, class 5)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import fixedtime as ft
from fixedtime import paper
from fixedtime.results import ARRAY_NAMES


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    s = paper.paper_case(1)
    r = ft.simulate(s.plant, ft.ComputedTorque(model=s.model), s.reference, q0=s.q0, t_final=0.05)
    path = tmp_path_factory.mktemp("load") / "good.npz"
    r.save(path)
    return r, path


def _arrays(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def _write(path, arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def test_good_file_round_trips(good):
    r, path = good
    back = ft.Result.load(path)
    np.testing.assert_array_equal(back.q, r.q)
    assert back.status == "ok" and back.t_stop == r.t_stop


def _broken(tmp_path, good, kind):
    _, path = good
    a = _arrays(path)
    p = tmp_path / f"{kind}.npz"
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "truncated":
        p.write_bytes(path.read_bytes()[: os.path.getsize(path) // 2])
    elif kind == "random":
        p.write_bytes(np.random.default_rng(0).bytes(4096))
    elif kind == "directory":
        p.mkdir()
    elif kind == "single_array":
        with open(p, "wb") as fh:
            np.save(fh, a["q"])
    elif kind == "missing_array":
        del a["tau"]
        _write(p, a)
    elif kind == "short_q":
        a["q"] = a["q"][:10]
        _write(p, a)
    elif kind == "wide_dq":
        a["dq"] = np.zeros((a["t"].size, 3))
        _write(p, a)
    elif kind == "nan_ok":
        a["q"] = np.full_like(a["q"], np.nan)
        _write(p, a)
    elif kind == "string_dtype":
        a["tau"] = np.array([["x", "y"]] * a["t"].size)
        _write(p, a)
    elif kind == "bad_status":
        meta = json.loads(str(a["metadata"]))
        meta["status"] = "great"
        a["metadata"] = np.array(json.dumps(meta))
        _write(p, a)
    elif kind == "bad_metadata":
        a["metadata"] = np.array("{not json")
        _write(p, a)
    elif kind == "t_not_increasing":
        a["t"] = a["t"][::-1].copy()
        _write(p, a)
    elif kind == "t_stop_outside":
        meta = json.loads(str(a["metadata"]))
        meta["t_stop"] = -5.0
        a["metadata"] = np.array(json.dumps(meta))
        _write(p, a)
    return p


CASES = {
    "empty": "empty", "truncated": "truncated or corrupt", "random": "not an .npz archive",
    "directory": "folder", "single_array": "single array", "missing_array": "missing arrays",
    "short_q": "'q' must have shape", "wide_dq": "'dq' must have shape", "nan_ok": "status 'ok' but",
    "string_dtype": "dtype", "bad_status": "status must be one of", "bad_metadata": "not JSON",
    "t_not_increasing": "not increasing", "t_stop_outside": "t_stop",
}


@pytest.mark.parametrize("kind", sorted(CASES))
def test_broken_file_named(kind, tmp_path, good):
    p = _broken(tmp_path, good, kind)
    with pytest.raises(ValueError) as info:
        ft.Result.load(p)
    msg = str(info.value)
    assert str(p) in msg and "not a fixedtime result file" in msg
    assert CASES[kind] in msg, msg


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        ft.Result.load(tmp_path / "nope.npz")


def test_nan_allowed_with_failed_status(tmp_path, good):
    _, path = good
    a = _arrays(path)
    meta = json.loads(str(a["metadata"]))
    meta["status"] = "non-finite"
    a["metadata"] = np.array(json.dumps(meta))
    a["tau"][-1] = np.nan
    r = ft.Result.load(_write(tmp_path / "nf.npz", a))
    assert r.status == "non-finite" and set(ARRAY_NAMES) <= set(a)
