"""The shared executor flags: parsing, the checks, and the executor they open."""

from __future__ import annotations

import argparse

import pytest
from _scaleout_helpers import assert_same_batch, batch_case

from fixedtime.cli import main
from fixedtime.commands._executor import add_executor_arguments, chunk_threads, executor_from_args
from fixedtime.executors import ProcessPool


def _parse(argv, **kw):
    p = argparse.ArgumentParser(prog="x")
    add_executor_arguments(p, **kw)
    return p.parse_args(argv)


def test_defaults_and_choices():
    a = _parse([])
    assert a.executor == "process"
    assert not any(hasattr(a, k) for k in ("workers", "scheduler", "address"))  # absent unless given
    assert _parse(["--workers", "3"]).workers == 3
    with pytest.raises(SystemExit) as e:
        _parse(["--executor", "mpi"])
    assert e.value.code == 2


@pytest.mark.parametrize("argv, word", [
    (["--executor", "process", "--scheduler", "tcp://127.0.0.1:8786"], "--scheduler"),
    (["--executor", "dask", "--address", "auto"], "--address"),
    (["--executor", "none", "--address", "auto"], "--address"),
    (["--workers", "0"], "--workers"),
    (["--executor", "dask", "--scheduler", "tcp://127.0.0.1:8786", "--workers", "3"], "--workers"),
])
def test_inconsistent_flags_are_value_errors_naming_the_flag(argv, word):
    with pytest.raises(ValueError, match=word):
        executor_from_args(_parse(argv))


def test_none_and_process_open_what_they_say_and_run_a_batch():
    a = _parse(["--executor", "none"])
    with executor_from_args(a) as ex:
        assert ex is None
    assert chunk_threads(a) is None
    a = _parse(["--executor", "process", "--workers", "2"])
    assert chunk_threads(a) == 1
    run = batch_case(runs=4)
    with executor_from_args(a) as ex:
        assert isinstance(ex, ProcessPool) and ex._max_workers == 2
        got = run(executor=ex, chunk_size=2)
    assert_same_batch(run(), got)


def test_the_cli_turns_a_flag_error_into_exit_2(monkeypatch, capsys):
    # a throwaway command wired like the real ones will be, registered for this test only
    from fixedtime import cli

    def register(sub):
        p = sub.add_parser("xrun")
        add_executor_arguments(p)
        p.set_defaults(func=lambda args: executor_from_args(args) and 0)

    real = cli.importlib.import_module

    def fake(name, *package):
        if name == "fixedtime.commands.xrun":
            return argparse.Namespace(register=register)
        return real(name, *package)

    monkeypatch.setattr(cli, "COMMANDS", cli.COMMANDS + ["xrun"])
    monkeypatch.setattr(cli.importlib, "import_module", fake)
    assert main(["xrun", "--executor", "none", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scheduler" in err[0] and "Traceback" not in err[0]
