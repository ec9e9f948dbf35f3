"""How much memory a run or a batch needs, checked before anything is allocated.

:func:`check_run_size` is called by ``simulate``, ``simulate_batch`` (through
:func:`fixedtime.simulate.prepare`) and while a scenario file is loaded; the
command line reports its error like any other bad argument. The limit is
``FIXEDTIME_MEMORY_LIMIT`` (bytes, or with a unit: ``512M``, ``8G``, or a
share of the available memory: ``50%``); by default half the memory
available when the check runs.
"""

from __future__ import annotations

import os
import re

__all__ = ["memory_limit", "run_memory", "check_run_size", "check_count_size", "MemoryLimitError", "format_bytes"]

#: default share of the available memory one run or batch may use
DEFAULT_SHARE = 0.5
ENV = "FIXEDTIME_MEMORY_LIMIT"
_UNITS = {"": 1, "B": 1, "K": 1024, "M": 1024 ** 2, "G": 1024 ** 3, "T": 1024 ** 4}


class MemoryLimitError(ValueError):
    """A run or batch that would need more memory than the limit allows."""


def format_bytes(n) -> str:
    n = float(n)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def available_memory() -> int:
    """Bytes of memory available now (MemAvailable on Linux; else physical memory)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover
        return 8 * 1024 ** 3


def memory_limit() -> int:
    """The limit in bytes (``FIXEDTIME_MEMORY_LIMIT`` or half the available memory)."""
    text = os.environ.get(ENV, "").strip()
    if not text:
        return int(DEFAULT_SHARE * available_memory())
    m = re.fullmatch(r"([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*(%|[KMGT]?i?B?)", text, flags=re.I)
    if not m:
        raise ValueError(f"{ENV} must be a number of bytes (optionally with K, M, G, T) or a percentage of the "
                         f"available memory (e.g. 8G, 50%), got {text!r}")
    value, unit = float(m.group(1)), m.group(2).upper().replace("I", "").replace("B", "")
    if unit == "%":
        if not 0 < value <= 100:
            raise ValueError(f"{ENV} as a percentage must be in (0, 100], got {text!r}")
        return int(value / 100 * available_memory())
    return int(value * _UNITS[unit])


def run_memory(n_steps, n, nx=0, *, save_every=1, runs=1) -> int:
    """Bytes a run (``runs=1``) or batch of ``runs`` runs of ``n_steps`` steps
    with ``n`` joints and ``nx`` controller states needs: the time-only terms
    on the half-step grid (time, reference position/velocity/acceleration,
    disturbance, twice over while they are evaluated), the kept samples
    (q, dq, tau, controller state, ||sigma||; every ``save_every``-th step, 0 =
    none; a single run's buffers are copied once into its Result) and the
    per-run metrics."""
    n_steps, n, nx, runs = int(n_steps), int(n), int(nx), int(runs)
    grid = 2 * n_steps + 1
    per_grid = 2 * 8 * (1 + 4 * n)
    samples = 0 if save_every <= 0 else n_steps // int(save_every) + 1
    per_sample = 8 * (3 * n + nx + 1) * (2 if runs == 1 else 1)
    return grid * per_grid + runs * samples * per_sample + runs * 8 * (16 * n + 8)


def check_run_size(n_steps, n, nx=0, *, save_every=1, runs=1, what="the run") -> int:
    """Refuse (:class:`MemoryLimitError`, a ValueError) a run that would need
    more than :func:`memory_limit`; returns the bytes it needs."""
    need = run_memory(n_steps, n, nx, save_every=save_every, runs=runs)
    limit = memory_limit()
    if need > limit:
        shape = f"{int(n_steps):,} steps" + (f" x {int(runs):,} runs" if runs != 1 else "")
        kept = "" if save_every == 1 else (", no trajectories kept" if save_every <= 0
                                           else f", every {int(save_every)}th sample kept")
        raise MemoryLimitError(
            f"{what} would need about {format_bytes(need)} of memory ({shape}{kept}), more than the limit of "
            f"{format_bytes(limit)} (set {ENV} to change it); shorten t_final, enlarge dt, or keep fewer "
            "samples (save_every)")
    return need


def check_count_size(name, count, bytes_each, *, what, shape=None) -> int:
    """Refuse (:class:`MemoryLimitError`) a setting ``name`` = ``count`` whose arrays,
    ``bytes_each`` per unit of ``count`` (``what`` says what one unit keeps), would need
    more than :func:`memory_limit`; returns the bytes they need. For the settings that
    size an array outside a run (a study's samples, a reference block). ``shape``: how
    ``count`` is made up when ``name`` is a product of settings (e.g. "8 x 13 x 4")."""
    need = int(count) * int(bytes_each)
    limit = memory_limit()
    if need > limit:
        value = f"{int(count):,}" if shape is None else f"{shape} = {int(count):,}"
        raise MemoryLimitError(
            f"{name} = {value} would need about {format_bytes(need)} of memory ({what}: "
            f"{format_bytes(bytes_each)} each), more than the limit of {format_bytes(limit)} (set {ENV} to "
            f"change it); give a smaller {name}")
    return need
