"""benchmarks/compare_trees.py: the summary arithmetic and its refusals (the timing
itself is a measurement, not a test)."""

from __future__ import annotations

import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("compare_trees", ROOT / "benchmarks" / "compare_trees.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_summary_is_medians_and_per_round_ratios():
    ct = _script()
    before = [{"x": 10.0}, {"x": 20.0}, {"x": 40.0}]
    after = [{"x": 11.0}, {"x": 18.0}, {"x": 60.0}]
    (row,) = ct.summarise(before, after)
    assert row["before"] == 20.0 and row["after"] == 18.0
    assert row["ratio_of_medians"] == pytest.approx(0.9)
    # per-round ratios 1.1, 0.9, 1.5
    assert row["per_round_median"] == pytest.approx(1.1)
    assert (row["per_round_min"], row["per_round_max"]) == (pytest.approx(0.9), pytest.approx(1.5))


def test_refuses_what_is_not_a_source_tree_and_bad_counts(tmp_path, capsys):
    ct = _script()
    with pytest.raises(SystemExit, match="not a source tree"):
        ct.main([str(tmp_path), str(ROOT / "src")])
    with pytest.raises(SystemExit):
        ct.main([str(ROOT / "src"), str(ROOT / "src"), "--rounds", "0"])
    assert "--rounds must be a whole number from 1 to 1000" in capsys.readouterr().err
