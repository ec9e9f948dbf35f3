"""Small surprises, each from the user's side: a file whose suffix is not the format
written, ragged initial states, a nested setting named by another flag, port ranges that
read differently from command to command, and 'nan' in a progress line (the last is in
tests/test_all_or_nothing.py beside certify's other progress tests)."""

from __future__ import annotations

import os

import pytest

import fixedtime as ft
from fixedtime.cli import main


def _fails(argv, capsys, tmp_path, monkeypatch):
    """Run the CLI in ``tmp_path``: exit 2, one line, no traceback, nothing written."""
    monkeypatch.chdir(tmp_path)
    before = set(os.listdir(tmp_path))
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert set(os.listdir(tmp_path)) == before
    return err


@pytest.mark.parametrize("name", ["run.txt", "run", "run.npz.bak", "run.json"])
def test_simulate_refuses_an_out_suffix_that_is_not_the_format_it_writes(name, capsys, tmp_path, monkeypatch):
    err = _fails(["simulate", "--t-final", "0.05", "--out", name], capsys, tmp_path, monkeypatch)
    assert f"--out {name!r}" in err and ".npz" in err and ".csv" in err


@pytest.mark.parametrize("name,kind", [("run.npz", "npz"), ("run.CSV", "csv")])
def test_simulate_writes_the_format_its_suffix_names(name, kind, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "--t-final", "0.05", "--out", name]) == 0
    head = (tmp_path / name).read_bytes()[:4]
    assert (head == b"PK\x03\x04") == (kind == "npz")  # an NPZ is a zip file
    if kind == "csv":
        assert head.startswith(b"#")


def test_result_save_refuses_a_suffix_other_than_npz(tmp_path):
    s = ft.paper_case(1)
    r = ft.simulate(s.plant, ft.ComputedTorque(s.model), s.reference, q0=s.q0, t_final=0.01)
    with pytest.raises(ValueError, match=r"'\.txt'.*\.npz"):
        r.save(tmp_path / "r.txt")
    assert list(tmp_path.iterdir()) == []
    assert ft.Result.load(r.save(tmp_path / "r.npz")).q.shape == r.q.shape


@pytest.mark.parametrize("flag", ["--json", "--markdown"])
def test_bench_refuses_a_file_suffix_that_is_not_its_format(flag, capsys, tmp_path, monkeypatch):
    err = _fails(["bench", "--quick", flag, "out.txt"], capsys, tmp_path, monkeypatch)
    assert flag in err and (".json" in err or ".md" in err)


@pytest.mark.parametrize("field", ["q0", "dq0"])
@pytest.mark.parametrize("rows", [[[0.1, 0.2], [0.3]], [[0.1, 0.2], 0.3]])
def test_ragged_initial_states_get_the_library_message(field, rows):
    s = ft.paper_case(1)
    kw = {"q0": [[0.1, 0.2], [0.3, 0.4]], field: rows}
    with pytest.raises(ValueError) as info:
        ft.simulate_batch(s.plant, ft.ComputedTorque(s.model), s.reference, t_final=0.01, window=(0.0, 0.01), **kw)
    msg = str(info.value)
    assert msg.startswith(field) and "rows differ in length" in msg and "inhomogeneous" not in msg


def test_a_radius_set_error_names_the_setting_not_the_flag_of_the_same_name(capsys, tmp_path, monkeypatch):
    """--radius-set theta_switch=... is a setting of the radius search's controller; the
    message names it as written, not as certify's own --theta-switch flag."""
    err = _fails(["certify", "--out", "c", "--radius-set", "theta_switch=bogus"], capsys, tmp_path, monkeypatch)
    assert "--radius-set" in err and "theta_switch" in err and "--theta-switch" not in err


@pytest.mark.parametrize("argv", [
    ["robustness", "--out", "r", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:{port}"],
    ["certify", "--out", "c", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:{port}"],
    ["tune", "--controller", "ctc", "--out", "t", "--storage", "postgresql://user@127.0.0.1:{port}/db"],
], ids=["robustness", "certify", "tune"])
@pytest.mark.parametrize("port", ["0", "65536", "x1"])
def test_a_port_to_connect_to_reads_1_to_65535_in_every_command(argv, port, capsys, tmp_path, monkeypatch):
    err = _fails([a.replace("{port}", port) for a in argv], capsys, tmp_path, monkeypatch)
    assert f"the port {port!r} is not a number in 1..65535" in err


def test_a_listening_port_may_be_0_which_the_explorer_says(capsys, tmp_path, monkeypatch):
    """The one port range that differs is a server's: 0 asks the system for a free port."""
    from fixedtime.executors import connect_port

    assert connect_port("1") == 1 and connect_port("65535") == 65535
    assert connect_port("0") is None and connect_port("65536") is None and connect_port("") is None
    err = _fails(["explore", "--port", "65536"], capsys, tmp_path, monkeypatch)
    assert "0..65535 (0: any free port)" in err
