"""Scale-out benchmark: a local Dask cluster against the in-process batch.

Runs one FTNSM Monte Carlo batch (paper case 1: true plant, disturbance (26),
reference (27), initial states spread around Table 1) twice on the same cores:

* in process: ``simulate_batch(executor=None, threads=--workers)``, the engine's
  batch split over ``--workers`` threads (the GIL released);
* on a local Dask cluster of ``--workers`` worker processes with one thread each,
  chunked by :func:`fixedtime.executors.auto_chunk_size` (or ``--chunk-size``).

and prints (and with ``--json`` writes) the wall times, the throughput ratio,
and the scheduling overhead per chunk: each chunk's compute time is measured
inside its worker, the overhead is what the workers' wall time holds beyond it
((workers x wall - sum of compute) / chunks). Both batches must agree bit for
bit; the script says so or fails.

    python benchmarks/scaleout.py                 # 10,000 runs of 10 s, 2 workers
    python benchmarks/scaleout.py --runs 2000 --t-final 5 --json out.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import Executor, Future


def _timed(fn, *args):
    t0, c0 = time.perf_counter(), time.thread_time()
    out = fn(*args)
    return out, (time.perf_counter() - t0, time.thread_time() - c0)


class TimingExecutor(Executor):
    """Wraps an executor: each call is timed inside the worker; ``times`` collects them."""

    def __init__(self, inner):
        self.inner = inner
        self.times = []
        self.cpu = []

    def submit(self, fn, /, *args):
        outer = Future()
        inner = self.inner.submit(_timed, fn, *args)

        def done(f):
            exc = f.exception()
            if exc is not None:
                outer.set_exception(exc)
            else:
                out, (secs, cpu) = f.result()
                self.times.append(secs)
                self.cpu.append(cpu)
                outer.set_result(out)

        inner.add_done_callback(done)
        return outer


def _case(runs, seed=0):
    import numpy as np

    from fixedtime.controllers.factory import make_controller
    from fixedtime.paper import paper_case

    s = paper_case(1)
    ctrl = make_controller("ftnsm", s.model, {})
    q0 = s.q0 + np.random.default_rng(seed).uniform(-0.3, 0.3, (runs, s.q0.size))
    return s, ctrl, q0


def _same(a, b):
    import numpy as np

    for k in ("status", "t_stop", "rms_error", "max_error", "convergence_time", "effort", "peak_tau", "tv_tau",
              "sigma_time"):
        x, y = getattr(a, k), getattr(b, k)
        if not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return False
    return True


def run(runs=10_000, t_final=10.0, workers=2, chunk_size=None):
    import fixedtime as ft
    from fixedtime import executors

    s, ctrl, q0 = _case(runs)
    kw = dict(t_final=t_final, disturbance=s.disturbance, window=(0.5 * t_final, t_final))
    steps = int(round(t_final / 1e-3))
    out = {"runs": runs, "t_final": t_final, "steps": steps, "workers": workers,
           "cpus": os.cpu_count(), "load_before": os.getloadavg()}
    ft.simulate_batch(s.plant, ctrl, s.reference, q0=q0[:4], threads=workers, **kw)  # warm: imports, first buffers
    t0, c0 = time.perf_counter(), time.process_time()
    here = ft.simulate_batch(s.plant, ctrl, s.reference, q0=q0, threads=workers, **kw)
    out["inprocess_s"] = time.perf_counter() - t0
    out["inprocess_cpu_s"] = time.process_time() - c0
    with executors.open_executor("dask", workers=workers) as ex:
        size = chunk_size or executors.auto_chunk_size(ex, runs, steps, s.q0.size)
        # warm every worker (imports of fixedtime and its engine), untimed
        ft.simulate_batch(s.plant, ctrl, s.reference, q0=q0[:2 * workers], executor=ex, chunk_size=1, **kw)
        tex = TimingExecutor(ex)
        t0 = time.perf_counter()
        there = ft.simulate_batch(s.plant, ctrl, s.reference, q0=q0, executor=tex, chunk_size=size, **kw)
        out["dask_s"] = time.perf_counter() - t0
    out["load_after"] = os.getloadavg()
    out["chunk_size"] = size
    out["chunks"] = len(tex.times)
    out["identical"] = _same(here, there)
    out["throughput_ratio"] = out["inprocess_s"] / out["dask_s"]
    compute = sum(tex.times)
    out["chunk_compute_median_s"] = statistics.median(tex.times)
    out["overhead_per_chunk_s"] = (workers * out["dask_s"] - compute) / len(tex.times)
    out["overhead_share"] = out["overhead_per_chunk_s"] / (compute / len(tex.times))
    out["dask_chunk_cpu_s"] = sum(tex.cpu)
    # CPU seconds per run: what a core does when it is not shared with other programs
    out["cpu_per_run_inprocess_s"] = out["inprocess_cpu_s"] / runs
    out["cpu_per_run_dask_s"] = out["dask_chunk_cpu_s"] / runs
    out["runs_per_s_inprocess"] = runs / out["inprocess_s"]
    out["runs_per_s_dask"] = runs / out["dask_s"]
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=10_000)
    p.add_argument("--t-final", type=float, default=10.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--chunk-size", type=int, default=None, help="runs per chunk (default: sized by run cost)")
    p.add_argument("--json", default=None, help="write the figures to this file")
    a = p.parse_args(argv)
    if a.runs < 1 or a.workers < 1 or not a.t_final > 0 or (a.chunk_size is not None and a.chunk_size < 1):
        p.error("--runs, --workers, --chunk-size must be >= 1 and --t-final > 0")
    r = run(a.runs, a.t_final, a.workers, a.chunk_size)
    print(f"{r['runs']} FTNSM runs of {r['t_final']:g} s, {r['workers']} workers, load "
          f"{r['load_before'][0]:.1f} -> {r['load_after'][0]:.1f}")
    print(f"  in process ({r['workers']} threads): {r['inprocess_s']:.1f} s ({r['runs_per_s_inprocess']:.0f} runs/s)")
    print(f"  Dask local cluster ({r['workers']} processes): {r['dask_s']:.1f} s ({r['runs_per_s_dask']:.0f} runs/s), "
          f"{r['chunks']} chunks of {r['chunk_size']}")
    print(f"  throughput ratio Dask / in process: {100 * r['throughput_ratio']:.1f} %  (target >= 80 %)")
    print(f"  per-chunk overhead: {1e3 * r['overhead_per_chunk_s']:.1f} ms on a median chunk of "
          f"{r['chunk_compute_median_s']:.2f} s = {100 * r['overhead_share']:.2f} %  (target <= 5 %)")
    print(f"  CPU per run: in process {1e3 * r['cpu_per_run_inprocess_s']:.1f} ms, in a Dask chunk "
          f"{1e3 * r['cpu_per_run_dask_s']:.1f} ms (ratio {r['cpu_per_run_inprocess_s'] / r['cpu_per_run_dask_s']:.2f})")
    print(f"  results identical: {r['identical']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(r, f, indent=1)
    return 0 if r["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
