"""Gains files (controllers/gains_file.py): a flat TOML table, read and written by
the controllers package."""

from __future__ import annotations

import pytest

from fixedtime.controllers.gains_file import read_gains_toml, write_gains_toml


def test_round_trip_and_the_file_text(tmp_path):
    p = write_gains_toml(tmp_path / "g.toml", "ftnsm", {"Gamma": 0.02, "a1": (1.6, 1.7)},
                         comment="tuned\nby hand")
    assert p.read_text() == '# tuned\n# by hand\ncontroller = "ftnsm"\nGamma = 0.02\na1 = [1.6, 1.7]\n'
    assert read_gains_toml(p) == ("ftnsm", {"Gamma": 0.02, "a1": (1.6, 1.7)})
    assert read_gains_toml(p, "ftnsm")[0] == "ftnsm"
    q = write_gains_toml(tmp_path / "c.toml", "ctc", {"Kp": 100, "Kd": (20.0, 21.5)})
    assert q.read_text() == 'controller = "ctc"\nKp = 100\nKd = [20.0, 21.5]\n'
    assert read_gains_toml(q) == ("ctc", {"Kp": 100, "Kd": (20.0, 21.5)})


def test_the_tuning_reader_agrees(tmp_path):
    tuning = pytest.importorskip("fixedtime.studies.tuning")
    p = write_gains_toml(tmp_path / "g.toml", "anftsmc", {"xi": 0.7})
    assert tuning.read_gains_toml(p) == read_gains_toml(p)


@pytest.mark.parametrize("text,controller,words", [
    ("Kp = 1.0\n", None, ["no 'controller' key"]),
    ('controller = "pid"\n', None, ["unknown controller 'pid'", "ctc"]),
    ('controller = "ctc"\nKp = 100.0\n', "ftnsm", ["holds ctc gains, not ftnsm"]),
    ('controller = "ctc"\n[x]\nKp = 1\n', None, ["flat table", "nested tables: ['x']"]),
    ('controller = "ctc"\nKp = -1.0\n', None, ["Kp"]),
    ("controller = \n", None, ["not valid TOML"]),
])
def test_bad_files_are_refused_naming_the_problem(tmp_path, text, controller, words):
    p = tmp_path / "g.toml"
    p.write_text(text)
    with pytest.raises(ValueError) as info:
        read_gains_toml(p, controller)
    for w in words:
        assert w in str(info.value)
    assert "--" not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        read_gains_toml(tmp_path / "missing.toml")
