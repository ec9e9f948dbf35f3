"""benchmarks/reference_runs.py's comparison of two builds' arrays, on files made here:
equal files agree (NaNs included), one changed bit or one array in one file only is
reported by key, and the command's exit code says so."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("reference_runs", ROOT / "benchmarks" / "reference_runs.py")
reference_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reference_runs)


def test_compare_reports_each_key_that_differs(tmp_path, capsys):
    a = {"x:q": np.array([1.0, np.nan]), "y:tau": np.arange(3.0), "z:code": np.array([1, 2])}
    np.savez(tmp_path / "a.npz", **a)
    np.savez(tmp_path / "same.npz", **{k: v.copy() for k, v in a.items()})
    assert reference_runs.compare(tmp_path / "a.npz", tmp_path / "same.npz") == []
    b = dict(a, **{"y:tau": np.nextafter(np.arange(3.0), 10.0)})  # one ulp on each entry
    b.pop("z:code")
    b["w:extra"] = np.zeros(1)
    np.savez(tmp_path / "b.npz", **b)
    assert reference_runs.compare(tmp_path / "a.npz", tmp_path / "b.npz") == ["w:extra", "z:code", "y:tau"]
    assert reference_runs.main(["--compare", str(tmp_path / "a.npz"), str(tmp_path / "b.npz")]) == 1
    assert reference_runs.main(["--compare", str(tmp_path / "a.npz"), str(tmp_path / "same.npz")]) == 0
    assert "differ: []" in capsys.readouterr().out
    assert reference_runs.main([]) == 2
