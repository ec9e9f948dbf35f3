"""Helpers the scale-out tests ship to worker processes (importable there via
PYTHONPATH / sys.path, see conftest.py)."""

from __future__ import annotations

import os
import signal
from concurrent.futures import Executor

import numpy as np


def die_once_then(marker, die, fn, *args):
    """Kill this worker process (SIGKILL, no clean-up) if ``die`` and ``marker``
    does not exist yet (then written with this process id); else ``fn(*args)``."""
    if die:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            pass
        else:
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            os.kill(os.getpid(), signal.SIGKILL)
    return fn(*args)


class KillOnce(Executor):
    """Wraps an executor: the ``at``-th submission (0-based) kills the worker
    process that runs it, once; ``submissions`` counts every submit."""

    def __init__(self, inner, marker, at=2):
        self.inner, self.marker, self.at = inner, str(marker), at
        self.submissions = 0

    def submit(self, fn, /, *args, **kwargs):
        die = self.submissions == self.at
        self.submissions += 1
        return self.inner.submit(die_once_then, self.marker, die, fn, *args, **kwargs)

    def killed_pid(self):
        with open(self.marker) as f:
            return int(f.read())


def pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def batch_case(runs=12):
    """A small FTNSM batch (trajectories kept, measurement noise on) and its in-process result."""
    import fixedtime as ft
    from fixedtime.controllers.factory import make_controller
    from fixedtime.paper import paper_case

    s = paper_case(1)
    c = make_controller("ftnsm", s.model, {})
    q0 = s.q0 + np.random.default_rng(3).uniform(-0.2, 0.2, (runs, 2))
    kw = dict(q0=q0, t_final=0.5, disturbance=s.disturbance, window=(0.0, 0.5), save_every=10, noise_q=1e-4,
              seed=11)

    def run(**extra):
        return ft.simulate_batch(s.plant, c, s.reference, **kw, **extra)

    return run


FIELDS = ["status", "t_stop", "rms_error", "max_error", "convergence_time", "effort", "peak_tau", "tv_tau",
          "sigma_time", "t", "q", "dq", "tau", "controller_state", "q_ref", "dq_ref", "sigma_norm"]


def assert_same_batch(a, b):
    for k in FIELDS:
        x, y = getattr(a, k), getattr(b, k)
        if x is None:
            assert y is None, k
        else:
            assert x.shape == y.shape, k
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), k
