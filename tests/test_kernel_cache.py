"""The source-hash kernel cache: every compiled kernel files its machine code
under fixedtime's own cache folder, one entry per kernel.

Numba's cache index keys an entry by signature and bytecode but not by compile
flags, so one function object compiled twice (parallel and serial) would share
one entry and serve one kernel's machine code to the other; the two batch
kernels must therefore have separate cache files.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np

import fixedtime  # noqa: F401  (imports the kernels inside the cache context)
import fixedtime as ft
from fixedtime import _cache


def _in_cache(dispatcher) -> bool:
    """Whether the dispatcher's cache folder is inside fixedtime's cache folder."""
    return Path(dispatcher._cache.cache_path).is_relative_to(_cache.cache_dir())


def test_batch_kernels_have_their_own_cache_entries():
    from fixedtime._kernels.batch import batch_kernel

    par, ser = batch_kernel(0, 0, 1), batch_kernel(0, 0, 1, serial=True)
    assert _in_cache(par) and _in_cache(ser)
    # separate index files (the cache names them by qualified name and first line)
    assert par._cache._impl.filename_base != ser._cache._impl.filename_base
    assert par.targetoptions.get("parallel") and not ser.targetoptions.get("parallel")
    assert ser.targetoptions.get("nogil")
    # one source: the same bytecode
    assert par.py_func.__code__.co_code == ser.py_func.__code__.co_code


def test_loop_tree_and_tick_kernels_share_the_cache():
    from fixedtime._kernels import loop, tree

    for k in (loop.run_kernel(0, 0, 1), loop.run_kernel(2, 2, 0), loop.tick_kernel(0, 2),
              tree.tree_mb, tree.tree_forward):
        assert _in_cache(k)


def test_each_family_gets_its_own_kernel_and_cache_entry():
    """One compiled copy per (plant family, model family, law), each under its own
    name (own cache index), binding only that family's functions."""
    from fixedtime._kernels import families, loop

    kernels = {(p, m, c): loop.run_kernel(p, m, c) for p in families.PLANTS for m in (p,) for c in families.LAWS}
    names = {k: v.py_func.__name__ for k, v in kernels.items()}
    assert len(set(names.values())) == len(kernels)
    assert len({v._cache._impl.filename_base for v in kernels.values()}) == len(kernels)
    for (p, m, c), k in kernels.items():
        g = k.py_func.__globals__
        assert g["_PLANT_ACCEL"] is families.PLANTS[p][1]
        assert g["_MODEL_BIAS"] is families.PLANTS[m][2]
        assert g["_LAW"] is families.LAWS[c][1]
        assert k.py_func.__code__.co_code == loop._run.__code__.co_code  # one source
    # asking for a kernel compiles nothing: compile on first use (no run uses an n-link
    # plant with a two-link model under ANFTSMC)
    assert loop.run_kernel(1, 0, 2).signatures == []
    # the module's own template is untouched
    assert loop._PLANT_ACCEL is None and loop._LAW is None


def test_the_implicit_solver_is_compiled_only_for_runs_that_ask_for_it():
    from fixedtime._kernels import families, loop
    from fixedtime.controllers.ftnsm import FTNSM_CODE, _ftnsm_implicit

    ex = loop.run_kernel(0, 0, FTNSM_CODE)
    im = loop.run_kernel(0, 0, FTNSM_CODE, implicit=True)
    assert ex is not im and ex.py_func.__name__ != im.py_func.__name__
    explicit_law = families.ftnsm_law_explicit.py_func.__globals__["_ftnsm_implicit"]
    assert explicit_law is families._implicit_not_compiled and explicit_law is not _ftnsm_implicit
    # the choice follows the option rows: one implicit row in a batch picks the full law
    c = ft.make_controller("ftnsm", ft.paper_case(1).model, {})
    ci = ft.make_controller("ftnsm", ft.paper_case(1).model, {"discretization": "implicit"})
    co, coi = c.kernel_spec()[2], ci.kernel_spec()[2]
    assert not families.needs_implicit(FTNSM_CODE, co) and families.needs_implicit(FTNSM_CODE, coi)
    assert families.needs_implicit(FTNSM_CODE, np.stack([co, coi, co]))
    assert not families.needs_implicit(0, coi)  # CTC has no such option
    # the explicit-only copy, were it ever handed an implicit row, gives a non-finite command
    # (the run stops, status non-finite) instead of running the explicit law under that name
    _, g, _ = ci.kernel_spec()
    R = np.zeros((1, 2))
    M0 = np.eye(2)
    tau, dxc, W = np.zeros(2), np.zeros(2), np.zeros((8, 2))
    args = (g, coi, 2, 0.0, 1e-3, np.array([0.3, -0.2]), np.zeros(2), R, R, R, 0, np.zeros(2), M0, np.zeros(2))
    assert np.isnan(families.law_ftnsm(*args, tau, dxc, W)) and np.isnan(tau).all()
    assert np.isfinite(families.law_ftnsm_implicit(*args, tau, dxc, W)) and np.isfinite(tau).all()


def test_unknown_family_codes_are_refused():
    import pytest

    from fixedtime._kernels import loop

    with pytest.raises(ValueError, match="plant family"):
        loop.run_kernel(7, 0, 1)
    with pytest.raises(ValueError, match="control law"):
        loop.tick_kernel(0, 9)


def test_cached_njit_puts_a_late_module_into_the_cache(tmp_path, monkeypatch):
    # a module imported after fixedtime (as a study's kernels are) still caches in cache_dir()
    src = ("from fixedtime._cache import cached_njit\n\n\n"
           "@cached_njit\ndef twice(x):\n    return 2.0 * x\n\n\n"
           "@cached_njit(inline='always')\ndef thrice(x):\n    return 3.0 * x\n")
    (tmp_path / "late_kernels_mod.py").write_text(src)
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("late_kernels_mod")
    try:
        assert mod.twice(np.float64(2.0)) == 4.0 and mod.thrice(1.0) == 3.0
        assert _in_cache(mod.twice) and _in_cache(mod.thrice)
        # outside the context the user's own Numba setting is back
        from numba.core import config
        assert config.CACHE_DIR != str(_cache.cache_dir())
    finally:
        sys.modules.pop("late_kernels_mod", None)
    assert _cache._DECORATOR.search(src.encode())


def test_source_hash_sees_every_way_of_compiling():
    for text, hit in [(b"@njit(cache=True)\ndef f(): pass\n", True),
                      (b"    @numba.njit\n", True),
                      (b"@cached_njit\n", True),
                      (b"k = njit(cache=True, parallel=True)(_body)\n", True),
                      (b"the loop is compiled with numba njit\n", False)]:
        assert bool(_cache._DECORATOR.search(text)) is hit, text
    assert _cache._DECORATOR.search(b"    return specialise(_many, name)\n")
    # the batch module compiles by specialising a template, not by decorator: it must still count
    batch = Path(_cache.__file__).parent / "_kernels" / "batch.py"
    assert _cache._DECORATOR.search(batch.read_bytes())
