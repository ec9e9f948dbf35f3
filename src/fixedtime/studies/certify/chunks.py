"""The units of work of a certificate: chunks of closed-loop runs or of
reduced-dynamics starts, run on any executor and saved as they finish."""

from __future__ import annotations

import json
import time

import numpy as np

from ..._io import atomic_path
from .reduced import reduced_times
from .settings import CLOSED_LOOP_CONFIGS, STATUS_CODES

def _paper_setup():
    from ... import paper

    return paper.paper_case(1)


def _controller(config, model, theta_switch):
    from ...controllers.factory import make_controller

    name, sets = CLOSED_LOOP_CONFIGS[config]
    sets = dict(sets)
    if name == "ftnsm" and sets.get("surface") == "ftnsm":
        sets["theta_switch"] = theta_switch
    return make_controller(name, model, sets)


def _initial_states(setup, e0, de0):
    qd, dqd, _ = setup.reference(0.0)
    return qd + e0, dqd + de0


def _run_chunk(spec):
    """Run one chunk (top level, picklable): a dict of arrays comes back."""
    threads = spec.get("threads")
    if threads:
        import numba

        numba.set_num_threads(int(threads))
    t_start = time.perf_counter()
    s = spec["settings"]
    kind = spec["kind"]
    if kind == "reduced":
        T, T0 = reduced_times(spec["e0"], tolerances=s["tolerances"], surface=spec["name"],
                              theta_switch=s["theta_switch"])
        return dict(time=T, time_zero=T0, wall=time.perf_counter() - t_start)
    from ...batch import simulate_batch

    setup = _paper_setup()
    ctrl = _controller(spec["name"], setup.model, s["theta_switch"])
    q0, dq0 = _initial_states(setup, spec["e0"], spec["de0"])
    dt = s["dt"] / 10.0 if kind == "dtcheck" else s["dt"]
    t_final = min(s["t_final"], 2.0) if kind == "dtcheck" else s["t_final"]
    band = spec["sigma_band"]
    r = simulate_batch(setup.plant, ctrl, setup.reference, q0=q0, dq0=dq0, t_final=t_final, dt=dt,
                       disturbance=setup.disturbance, bound=s["bound"], tolerances=s["tolerances"],
                       sigma_band=band, window=(0.5 * t_final, t_final))
    status = np.array([STATUS_CODES[x] for x in r.status], dtype=np.int8)
    return dict(status=status, t_stop=r.t_stop, conv_joint=r.convergence_time,
                conv=r.convergence_time.max(axis=2), sigma_time=r.sigma_time,
                peak_tau=r.peak_tau.max(axis=1), max_error=r.max_error.max(axis=1),
                wall=time.perf_counter() - t_start)


def _calibrate_band(config, settings):
    """Residual band of ||sigma||: 1.5 x its largest value over the second half of
    a run from the Table 1 case 1 state (nan for controllers without sigma)."""
    from ...simulate import simulate

    setup = _paper_setup()
    ctrl = _controller(config, setup.model, settings.theta_switch)
    res = simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, t_final=settings.t_final,
                   dt=settings.dt, disturbance=setup.disturbance, bound=settings.bound)
    sig = res.sigma_norm
    if sig is None or not res.ok or (sig < 0).all():
        return float("nan")
    late = sig[res.t >= 0.5 * settings.t_final]
    return float(1.5 * late.max())


def _save_chunk(path, arrays, meta):
    with atomic_path(path, suffix=".npz") as tmp:
        np.savez(tmp, __meta__=np.array(json.dumps(meta)), **arrays)


def _load_chunk(path, meta):
    """The arrays of a saved chunk, or None when it must be (re)computed: absent,
    of other settings, or unreadable. An unreadable chunk (truncated, corrupt,
    wrong arrays) is reported naming the file, removed, and recomputed."""
    import warnings
    import zipfile
    import zlib
    from pathlib import Path

    path = Path(path)
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as f:
            if json.loads(str(f["__meta__"])) != meta:
                return None
            got = {k: f[k] for k in f.files if k != "__meta__"}
        rows = meta.get("b", 0) - meta.get("a", 0)
        for k, v in got.items():
            if k != "wall" and (v.ndim == 0 or v.shape[0] != rows):
                raise ValueError(f"array {k!r} has shape {v.shape}, expected {rows} rows")
        if not got:
            raise ValueError("it holds no arrays")
        return got
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        warnings.warn(f"certify --resume: chunk {path} is unreadable ({type(exc).__name__}: {exc}); "
                      "recomputing it", RuntimeWarning, stacklevel=2)
        try:
            path.unlink()
        except OSError:
            pass
        return None
