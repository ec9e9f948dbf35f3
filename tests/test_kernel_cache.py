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
from fixedtime import _cache


def _in_cache(dispatcher) -> bool:
    """Whether the dispatcher's cache folder is inside fixedtime's cache folder."""
    return Path(dispatcher._cache.cache_path).is_relative_to(_cache.cache_dir())


def test_batch_kernels_have_their_own_cache_entries():
    from fixedtime._kernels.batch import simulate_many, simulate_many_serial

    assert _in_cache(simulate_many) and _in_cache(simulate_many_serial)
    # separate index files (the cache names them by qualified name and first line)
    assert simulate_many._cache._impl.filename_base != simulate_many_serial._cache._impl.filename_base
    assert simulate_many.targetoptions.get("parallel") and not simulate_many_serial.targetoptions.get("parallel")
    assert simulate_many_serial.targetoptions.get("nogil")
    # one source: the same bytecode
    assert simulate_many.py_func.__code__.co_code == simulate_many_serial.py_func.__code__.co_code


def test_loop_tree_and_tick_kernels_share_the_cache():
    from fixedtime._kernels import loop, tree

    for k in (loop.simulate_one, loop.control_tick, tree.tree_mb, tree.tree_forward):
        assert _in_cache(k)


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
    # the batch module compiles by call, not by decorator: it must still count
    batch = Path(_cache.__file__).parent / "_kernels" / "batch.py"
    assert _cache._DECORATOR.search(batch.read_bytes())
