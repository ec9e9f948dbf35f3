"""Remote clusters from every command that advertises them: certify and robustness reach
a Dask scheduler given by --scheduler (certify's --workers used to default to 2 and
refuse it), a closed port fails at once naming the address, a port that is not a number
names its flag, and a loopback Ray address stays loopback."""

from __future__ import annotations

import argparse
import socket
import time

import pytest
from conftest import need

from fixedtime.cli import build_parser, main


def _closed_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]  # nothing listens once the socket is closed


@pytest.fixture(scope="module")
def scheduler():
    """The address of a running Dask scheduler with two workers (a "remote" cluster)."""
    need("distributed", "dask")
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        yield cluster.scheduler_address


CERTIFY = ["certify", "--samples", "8", "--closed-loop-samples", "8", "--configs", "ctc", "--chunk-size", "4",
           "--t-final", "0.5", "--no-figures", "--continuous-samples", "0", "--radius-directions", "0"]


def test_certify_runs_on_a_dask_scheduler(scheduler, tmp_path, capsys):
    rc = main(CERTIFY + ["--out", str(tmp_path / "c"), "--executor", "dask", "--scheduler", scheduler])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert (tmp_path / "c" / "CERTIFICATE.md").is_file()
    # and the same certificate in this process
    rc = main(CERTIFY + ["--out", str(tmp_path / "n"), "--executor", "none"])
    assert rc == 0
    import numpy as np

    a, b = (np.load(tmp_path / d / "certificate.npz") for d in ("c", "n"))
    for k in a.files:
        if a[k].dtype.kind == "f":
            assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_robustness_runs_on_a_dask_scheduler(scheduler, tmp_path, capsys):
    rc = main(["robustness", "--quick", "--factor", "param_scale", "--seeds", "1", "--out", str(tmp_path / "r"),
               "--executor", "dask", "--scheduler", scheduler])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "r" / "ROBUSTNESS.md").is_file()


@pytest.mark.parametrize("argv", [["--executor", "dask", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"],
                                  ["--executor", "ray", "--address", "ray://127.0.0.1:10001", "--workers", "2"]])
def test_workers_with_a_remote_cluster_is_refused_naming_both(argv, tmp_path, capsys):
    assert main(CERTIFY + ["--out", str(tmp_path / "c"), *argv]) == 2
    err = capsys.readouterr().err
    assert "--workers sizes a local cluster" in err and argv[2] in err


def _help(command):
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[command]


@pytest.mark.parametrize("command", ["certify", "robustness"])
def test_the_executor_flags_are_one_declaration(command):
    text = _help(command).format_help()
    text = text[text.index("where the runs go"):].split("\n\n", 2)[:2]  # the group's help and its flags
    text = "\n".join(text)
    assert "--workers" in text and "(default: 2)" not in text and "(default: None)" not in text, text
    assert " ".join(text.split()).count("default: the CPU count") == 1
    assert _help(command).get_default("executor") == "process"
    defaults = [{a.dest: a.default for a in _help(c)._actions if a.dest in ("executor", "workers", "scheduler",
                                                                           "address")} for c in ("certify",
                                                                                                 "robustness")]
    assert defaults[0] == defaults[1]


@pytest.mark.parametrize("command,argv,flag", [
    (CERTIFY, ["--executor", "dask", "--scheduler", "tcp://127.0.0.1:{port}"], "--scheduler"),
    (["robustness", "--quick"], ["--executor", "dask", "--scheduler", "127.0.0.1:{port}"], "--scheduler"),
    (CERTIFY, ["--executor", "ray", "--address", "127.0.0.1:{port}"], "--address"),
    (CERTIFY, ["--executor", "ray", "--address", "ray://127.0.0.1:{port}"], "--address"),
])
def test_a_closed_port_fails_at_once_naming_the_address(command, argv, flag, tmp_path, capsys):
    port = _closed_port()
    argv = [a.format(port=port) for a in argv]
    t0 = time.monotonic()
    rc = main(command + ["--out", str(tmp_path / "o"), *argv])
    took = time.monotonic() - t0
    err = capsys.readouterr().err
    assert rc == 2 and took < 5.0, (rc, took, err)
    assert flag in err and f"127.0.0.1:{port}" in err and "connection refused" in err, err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("argv,flag,bad", [
    (["certify", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:abc"], "--scheduler", "'abc'"),
    (["robustness", "--executor", "ray", "--address", "ray://127.0.0.1:10x01"], "--address", "'10x01'"),
    (["certify", "--executor", "dask", "--scheduler", "tcp://127.0.0.1:70000"], "--scheduler", "'70000'"),
    (["tune", "--controller", "ctc", "--storage", "postgresql://u:secret@127.0.0.1:pg/db"], "--storage", "'pg'"),
])
def test_a_port_that_is_not_a_number_names_its_flag(argv, flag, bad, tmp_path, capsys):
    assert main(argv + ["--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert flag in err and bad in err and "invalid literal" not in err, err
    assert "secret" not in err


def test_a_loopback_ray_address_stays_loopback(monkeypatch):
    """Ray announces the node by its interface address unless told otherwise: given a
    loopback cluster address, the driver is started on 127.0.0.1 too."""
    ray = need("ray", "ray")
    import fixedtime.executors as E

    calls = []

    class Stop(Exception):
        pass

    def fake_init(**kw):
        calls.append(kw)
        raise Stop

    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    monkeypatch.setattr(ray, "init", fake_init)
    monkeypatch.setattr(E, "_reach", lambda kind, address, flag="address": E.check_address(kind, address))
    for address, loopback in (("127.0.0.1:6379", True), ("localhost:6379", True), ("10.1.2.3:6379", False),
                              ("ray://127.0.0.1:10001", False)):
        with pytest.raises(Stop):
            with E.open_executor("ray", address=address):
                pass
        assert calls[-1]["address"] == address
        assert (calls[-1].get("_node_ip_address") == "127.0.0.1") is loopback, (address, calls[-1])
