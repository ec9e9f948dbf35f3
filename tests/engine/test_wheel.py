"""A wheel of fixedtime, installed where no C compiler can be found, runs the paper's
reproduction: the compiled engine travels inside the wheel.

The wheel is built from the repository this file belongs to, installed into a fresh
virtual environment with ``--no-deps --no-index``. Its dependencies, numpy and
matplotlib, are the ones the running test has: a ``.pth`` file in the new environment
lists the site-packages folders of the environment that runs the suite (a virtualenv's
or the base interpreter's, whichever it is; ``--system-site-packages`` would give the
base interpreter's even when the suite runs in a virtualenv, where they may be missing).
A ``.pth`` line adds a folder without running the ``.pth`` files inside it, so the
development install's editable hook is not loaded from there. So that the editable development install of the
same interpreter cannot be what gets imported, the environment's ``sitecustomize``
removes the editable redirect finder from ``sys.meta_path`` and the repository from
``sys.path``; the test then checks that ``fixedtime`` and ``fixedtime._engine`` are
the files inside the environment. ``fixedtime reproduce`` runs with a PATH that holds
only the environment's bin folder (no cc, gcc, clang) and CC unset.
"""

from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
COMPILERS = ("cc", "gcc", "clang", "c99", "tcc", "icx", "x86_64-linux-gnu-gcc")

SITECUSTOMIZE = f'''
"""Hide the development (editable) install of fixedtime: this environment must import
the installed wheel."""
import sys

_root = {str(ROOT)!r}
sys.meta_path[:] = [f for f in sys.meta_path
                    if not type(f).__module__.startswith("_editable") and "fixedtime" not in repr(f)]
sys.path[:] = [p for p in sys.path if not (p == _root or p.startswith(_root + "/"))]
for _name in [m for m in sys.modules if m == "fixedtime" or m.startswith("fixedtime.")]:
    del sys.modules[_name]
'''


def suite_site_packages():
    """The site-packages folders on the running interpreter's path (its environment's,
    and the base interpreter's only where that environment includes them)."""
    dirs = [p for p in sys.path if Path(p).name in ("site-packages", "dist-packages") and Path(p).is_dir()]
    assert dirs, sys.path
    return dirs


def run(cmd, **kw):
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert proc.returncode == 0, f"{cmd}\nrc {proc.returncode}\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.mark.slow
def test_wheel_runs_reproduce_without_a_compiler(tmp_path):
    wheels = tmp_path / "wheels"
    # build offline with this interpreter's scikit-build-core where it has one
    isolation = ["--no-build-isolation"] if importlib.util.find_spec("scikit_build_core") else []
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", *isolation, "-w", str(wheels), str(ROOT)],
        timeout=900)
    (wheel,) = wheels.glob("fixedtime-*.whl")
    assert "-py3-none-any" not in wheel.name  # a platform wheel: it holds the compiled engine

    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", str(venv)], timeout=300)
    vpy = venv / "bin" / "python"
    site = run([str(vpy), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip()
    Path(site, "sitecustomize.py").write_text(SITECUSTOMIZE)
    Path(site, "running-suite-packages.pth").write_text("\n".join(suite_site_packages()) + "\n")
    run([str(vpy), "-m", "pip", "install", "--no-deps", "--no-index", "--no-build-isolation", str(wheel)],
        timeout=300)

    # a PATH with no C compiler: the environment's bin only, CC and friends unset
    env = {k: v for k, v in os.environ.items()
           if k not in ("CC", "CXX", "CFLAGS", "LDFLAGS", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(PATH=str(venv / "bin"), PYTHONNOUSERSITE="1", MPLBACKEND="Agg", HOME=str(tmp_path))
    for c in COMPILERS:
        assert shutil.which(c, path=env["PATH"]) is None, c

    probe = run([str(vpy), "-c",
                 "import json, shutil, fixedtime, fixedtime._engine as e; "
                 "print(json.dumps([fixedtime.__file__, e.__file__, shutil.which('cc')]))"],
                env=env, cwd=tmp_path, timeout=120)
    pkg, ext, cc = json.loads(probe.stdout.strip().splitlines()[-1])
    venv_real = str(venv.resolve())
    assert str(Path(pkg).resolve()).startswith(venv_real), pkg
    assert str(Path(ext).resolve()).startswith(venv_real), ext
    assert not str(Path(ext).resolve()).startswith(str(ROOT)), ext
    assert cc is None

    out = tmp_path / "results"
    fx = venv / "bin" / "fixedtime"
    cmd = [str(fx)] if fx.exists() else [str(vpy), "-m", "fixedtime"]
    run([*cmd, "reproduce", "--out", str(out), "--t-final", "3"], env=env, cwd=tmp_path, timeout=600)
    for name in ("REPORT.md", "REPORT.html", "metrics.csv", "metrics.json", "bounds.json"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    pngs = list(out.glob("**/*.png"))
    assert len(pngs) >= 3 and all(p.stat().st_size > 1000 for p in pngs)
    assert "FTNSM" in (out / "REPORT.md").read_text() or "ftnsm" in (out / "REPORT.md").read_text()
