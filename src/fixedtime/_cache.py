"""Where Numba keeps fixedtime's compiled kernels.

Numba's on-disk cache checks only the modification time of the file that
holds a cached function, not of the functions it calls in other files, so an
edited control law could silently keep running stale machine code. fixedtime
therefore caches into a folder named by a hash of its own sources: any change
to any module gives a fresh cache. The folder is
``$NUMBA_CACHE_DIR/fixedtime-<hash>`` when NUMBA_CACHE_DIR is set, else
``$XDG_CACHE_HOME/fixedtime/numba/<hash>`` (``~/.cache`` by default).
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

_PKG = Path(__file__).resolve().parent
# "@njit", "@numba.jit", "@cached_njit" decorators, "njit(...)(func)" calls, and
# "specialise(template, ...)" calls (a template compiles only through them)
_DECORATOR = re.compile(rb"^[ \t]*@[\w.]*jit\b|\bn?jit\([^)]*\)\(|\bspecialise\(\w", re.MULTILINE)


def source_hash() -> str:
    """Hash of every module that defines compiled code (has an ``@njit`` or
    ``@cached_njit`` decorator, compiles with ``njit(...)(func)``, or compiles a
    template with ``specialise(func, ...)``); a module that only mentions Numba
    in prose does not count."""
    h = hashlib.sha256()
    for path in sorted(_PKG.rglob("*.py")):
        data = path.read_bytes()
        if _DECORATOR.search(data):
            h.update(path.relative_to(_PKG).as_posix().encode())
            h.update(data)
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    tag = source_hash()
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env) / f"fixedtime-{tag}"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "fixedtime" / "numba" / tag


class kernel_cache:
    """Context manager: point Numba's cache at :func:`cache_dir` while the
    kernel modules are imported (decorated), then restore the user's setting."""

    def __enter__(self):
        from numba.core import config

        self._config = config
        self._old = config.CACHE_DIR
        try:
            d = cache_dir()
            d.mkdir(parents=True, exist_ok=True)
            config.CACHE_DIR = str(d)
        except OSError:
            pass  # unwritable home: Numba falls back to its own locations
        return self

    def __exit__(self, *exc):
        self._config.CACHE_DIR = self._old
        return False


def cached_njit(func=None, **options):
    """``numba.njit(cache=True, **options)`` with the cache in :func:`cache_dir`.

    Numba picks a function's cache folder when it is decorated, so kernels of a
    module imported later (after ``import fixedtime``, outside the package's
    ``kernel_cache`` block) need this decorator to share the source-hash cache;
    the module must also carry it literally (``@cached_njit``) so that
    :func:`source_hash` sees it. Usable bare or with options::

        @cached_njit
        def f(x): ...

        @cached_njit(inline="always")
        def g(x): ...
    """
    from numba import njit

    def wrap(f):
        with kernel_cache():
            return njit(cache=True, **options)(f)

    return wrap if func is None else wrap(func)


def bind_globals(template, name, **subs):
    """A plain-Python copy of ``template`` named ``name`` in which the module
    globals named in ``subs`` are replaced (see :func:`specialise`)."""
    import types

    for key in subs:
        if key not in template.__globals__:
            raise KeyError(f"{template.__name__} has no global {key!r} to specialise")
    env = dict(template.__globals__)
    env.update(subs)
    code = template.__code__.replace(co_name=name, co_qualname=name)
    func = types.FunctionType(code, env, name, template.__defaults__, template.__closure__)
    func.__qualname__ = name
    func.__module__ = template.__module__
    func.__doc__ = template.__doc__
    return func


def specialise(template, name, options=None, **subs):
    """A compiled copy of the plain function ``template`` in which the module
    globals named in ``subs`` are replaced, cached in :func:`cache_dir` under
    its own ``name``.

    This is how one loop body becomes a kernel per plant family and control
    law: the body calls ``_PLANT_ACCEL(...)``, ``_LAW(...)`` and so on, and each
    copy binds those names to one family's compiled functions. Numba then types
    and compiles only what that copy calls, and the copy caches like any
    module-level kernel: its calls are direct calls to other cached functions,
    not function pointers. The cache files a function under its qualified name
    (and its index keys the bytecode, which the copies share), so every copy
    gets a name of its own. ``options`` are the ``njit`` options (``cache`` is
    always on). Under ``NUMBA_DISABLE_JIT=1`` the copy is the plain Python
    function, with the same substitutions.
    """
    return cached_njit(**(options or {}))(bind_globals(template, name, **subs))
