"""``fixedtime bench``: how fast the library is on the machine it runs on.

Measured (paper case 1: true plant, disturbance (26), reference (27), dt = 1 ms):

* one 30 s run per controller, median of 5 after a warm-up run, by the C engine
  (its loop alone and the whole ``simulate()`` call); the same run through the
  Python-object loop (the loop in Python, law and dynamics in C) over a shorter
  horizon, scaled linearly to 30 s; the ratio; the paper's MATLAB times
  (:data:`fixedtime.paper.MATLAB_TIMES`);
* batch throughput of ``simulate_batch`` (FTNSM, metrics mode) in ns per
  sample-step for B = 100, 1,000, 10,000 (B x steps held constant, so larger
  batches run fewer steps), on one thread and on all threads
  (``simulate_batch(threads=...)``), and the peak memory of 10,000 runs x 30 s;
* the real-time step latency (median and 99th percentile of single calls);
* the time from starting a new Python process to its first 30 s simulation
  result, with Python's bytecode cache in place and with nothing cached (an empty
  ``PYTHONPYCACHEPREFIX``); the engine itself is compiled at install.

Shape: :class:`BenchSettings`, :func:`run` (a plain dict, as
:func:`run_benchmark`), :func:`evaluate_targets` (verdicts) and
:func:`format_report` / :func:`write`.
"""

from __future__ import annotations

from .study import (CONTROLLERS, BenchSettings, bench_batch, bench_memory, bench_realtime, bench_single,
                    bench_startup, machine, run, run_benchmark)
from .verdicts import TARGETS, evaluate_targets
from .write import format_report, write

Settings = BenchSettings

__all__ = ["BenchSettings", "Settings", "run", "run_benchmark", "evaluate_targets", "format_report", "write",
           "TARGETS", "CONTROLLERS", "machine", "bench_single", "bench_batch", "bench_memory", "bench_realtime",
           "bench_startup"]
