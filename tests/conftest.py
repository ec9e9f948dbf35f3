"""Shared by the whole suite: this folder is put on ``sys.path`` (pytest does so for the
folder of every conftest), so test files in subfolders can import the helpers below
and the modules beside this file (``python_loop``).

``@pytest.mark.extra("tune", ...)`` marks a test that needs optional extras of the
package beyond ``test``: where one is not installed, the test is skipped with the extra
and its install command as the reason, so that a contributor with the ``test`` extra
alone sees skips, not failures. In CI (``CI`` set), which installs every extra, a
missing one fails the test instead: nothing passes there by being skipped."""

from __future__ import annotations

from extras import require_extras


def pytest_configure(config):
    config.addinivalue_line("markers", "extra(*names): the test needs these extras of the package (skipped "
                                       "without them, failed in CI)")


def pytest_runtest_setup(item):
    for mark in item.iter_markers("extra"):
        require_extras(*mark.args)
