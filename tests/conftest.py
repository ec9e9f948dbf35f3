"""Shared by the whole suite: this folder is put on ``sys.path`` (pytest does so for the
folder of every conftest), so test files in subfolders can import the helpers below
and the modules beside this file (``python_loop``).

``@pytest.mark.extra("tune", ...)`` marks a test that needs optional extras of the
package beyond ``test``: where one is not installed, the test is skipped with the extra
and its install command as the reason, so that a contributor with the ``test`` extra
alone sees skips, not failures. In CI (``CI`` set), which installs every extra, a
missing one fails the test instead: nothing passes there by being skipped."""

from __future__ import annotations

import importlib.util
import os

import pytest

#: the package's extras and the modules each brings (pyproject.toml's optional-dependencies)
EXTRAS = {
    "robots": ("pinocchio",),  # example-robot-data is data only (no module)
    "tune": ("optuna", "cmaes"),
    "pandas": ("pandas",),
    "control": ("control",),
    "explore": ("bokeh", "selenium"),
    "dask": ("distributed",),
    "ray": ("ray",),
    "postgres": ("psycopg", "sqlalchemy"),
}


def missing_extras(*names):
    """The named extras some of whose modules are not importable here."""
    unknown = [n for n in names if n not in EXTRAS]
    if unknown:
        raise ValueError(f"unknown extra {unknown[0]!r}; the extras are {', '.join(EXTRAS)}")
    return [n for n in names if any(importlib.util.find_spec(m) is None for m in EXTRAS[n])]


def require_extras(*names):
    """Skip the running test (fail it in CI) unless the named extras are installed."""
    missing = missing_extras(*names)
    if missing:
        why = f"needs the {', '.join(missing)} extra: pip install 'fixedtime[{','.join(missing)}]'"
        if os.environ.get("CI"):
            pytest.fail(f"CI installs every extra, but this test {why}")
        pytest.skip(why)


def pytest_configure(config):
    config.addinivalue_line("markers", "extra(*names): the test needs these extras of the package (skipped "
                                       "without them, failed in CI)")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("extra"):
        require_extras(*mark.args)
