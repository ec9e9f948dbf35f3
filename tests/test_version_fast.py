"""``fixedtime --version`` answers without importing the engine or any numerical module
(it took 11 s under load when it imported the whole package), and ``import fixedtime``
still gives the whole API at once."""

from __future__ import annotations

import subprocess
import sys

import pytest
from sigterm_helpers import env

import fixedtime

#: the engine (the C extension) and every numerical module
HEAVY = ("numpy", "fixedtime._engine", "fixedtime._extension", "fixedtime.simulate",
         "fixedtime.controllers", "fixedtime.commands")


def _imported(argv):
    """(stdout, exit code, the modules the process imported) of ``python -X importtime *argv``."""
    r = subprocess.run([sys.executable, "-X", "importtime", *argv], env=env(), capture_output=True, text=True,
                       timeout=120)
    mods = [ln.split("|")[-1].strip() for ln in r.stderr.splitlines() if ln.startswith("import time:")]
    return r.stdout, r.returncode, mods


def test_python_m_fixedtime_version(tmp_path):
    out, rc, mods = _imported(["-m", "fixedtime", "--version"])
    assert rc == 0 and out.strip() == f"fixedtime {fixedtime.__version__}"
    assert "fixedtime" in mods
    assert not [m for m in mods if m.startswith(HEAVY)], [m for m in mods if m.startswith(HEAVY)]


def test_the_console_script_version(tmp_path):
    # the script pip writes for [project.scripts] fixedtime = "fixedtime.cli:main"
    script = tmp_path / "fixedtime"
    script.write_text("import sys\nfrom fixedtime.cli import main\nsys.exit(main())\n")
    out, rc, mods = _imported([str(script), "--version"])
    assert rc == 0 and out.strip() == f"fixedtime {fixedtime.__version__}"
    assert not [m for m in mods if m.startswith(HEAVY)]


@pytest.mark.parametrize("argv", [["-m", "fixedtime", "--help"], ["-c", "import fixedtime; print(fixedtime.simulate)"]])
def test_other_starts_import_the_package_as_before(argv):
    out, rc, mods = _imported(argv)
    assert rc == 0 and {"fixedtime.simulate", "fixedtime.batch", "fixedtime.realtime"} <= set(mods), out


def test_a_version_only_process_still_reaches_the_api():
    code = ("import sys; sys.orig_argv = [sys.executable, '-m', 'fixedtime', '--version']\n"
            "import fixedtime as ft\n"
            "assert not ft._loaded and 'fixedtime._engine' not in sys.modules\n"
            "print(ft.simulate.__name__, ft.RunOptions().dt, ft._loaded)")
    r = subprocess.run([sys.executable, "-c", code], env=env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["simulate", "0.001", "True"]
