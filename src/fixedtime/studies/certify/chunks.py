"""The units of work of a certificate: chunks of closed-loop runs or of
reduced-dynamics starts, run on any executor and saved as they finish."""

from __future__ import annotations

import json
import time

import numpy as np

from ..._io import atomic_path
from .reduced import reduced_times
from .case import _case, _controller, _Model, _paper_setup  # noqa: F401  (used here and by continuous)
from .data import STATUS_CODES

def _initial_states(setup, e0, de0):
    qd, dqd, _ = setup.reference(0.0)
    return qd + e0, dqd + de0


def _run_chunk(spec):
    """Run one chunk (top level, picklable): a dict of arrays comes back."""
    threads = spec.get("threads")
    if threads:
        from ..._extension import set_threads

        set_threads(int(threads))
    t_start = time.perf_counter()
    s = spec["settings"]
    kind = spec["kind"]
    if kind == "reduced":
        T, T0 = reduced_times(spec["e0"], tolerances=s["tolerances"], surface=spec["name"],
                              theta_switch=s["theta_switch"])
        return dict(time=T, time_zero=T0, wall=time.perf_counter() - t_start)
    if kind in ("radius", "grid"):
        return dict(_run_radius_chunk(spec), wall=time.perf_counter() - t_start)
    if kind == "continuous":
        return dict(_run_continuous_chunk(spec), wall=time.perf_counter() - t_start)
    from ...batch import simulate_batch

    case = _case(s)
    setup = case.setup
    ctrl = _controller(spec["name"], setup.model, s["theta_switch"], case=case)
    q0, dq0 = _initial_states(setup, spec["e0"], spec["de0"])
    dt = s["dt"] / 10.0 if kind == "dtcheck" else s["dt"]
    t_final = min(s["t_final"], 2.0) if kind == "dtcheck" else s["t_final"]
    band = spec["sigma_band"]
    r = simulate_batch(setup.plant, ctrl, setup.reference, q0=q0, dq0=dq0, t_final=t_final, dt=dt,
                       disturbance=setup.disturbance, bound=s["bound"], tolerances=s["tolerances"],
                       sigma_band=band, window=(0.5 * t_final, t_final))
    status = np.array([STATUS_CODES[x] for x in r.status], dtype=np.int8)
    out = dict(status=status, t_stop=r.t_stop, conv_joint=r.convergence_time,
               conv=r.convergence_time.max(axis=2), sigma_time=r.sigma_time,
               peak_tau=r.peak_tau.max(axis=1), max_error=r.max_error.max(axis=1),
               wall=time.perf_counter() - t_start)
    if s.get("robot") is not None:
        out["peak_tau_joint"] = r.peak_tau  # (B, n): the physical check against each joint's limit
    return out


def radius_grid(s):
    """The radii of the peak-torque runs: ``radius_grid`` values log-spaced over the bracket."""
    return np.logspace(np.log10(s["radius_low"]), np.log10(s["radius_high"]), s["radius_grid"])


def _run_radius_chunk(spec):
    """One rung of the step ladder: the survivable radius (kind "radius", with or
    without the torque limit) or the peak-torque grid (kind "grid"), all directions."""
    from .sampled import ladder_run, peak_torque_grid, survivable_radius

    s = spec["settings"]
    dt, hold = ladder_run(spec["step"], s["dt"])
    common = dict(dt=dt, hold=hold, config="ftnsm", theta_switch=s["theta_switch"], robot=s.get("robot"),
                  scale_gains=s.get("scale_gains", True), inertia=s.get("inertia", "check"),
                  controller_settings=dict(s["radius_controller_settings"]) or None, t_final=s["radius_t_final"],
                  tol=s["converge_tol"], bound=s["bound"])
    if spec["kind"] == "radius":
        r = survivable_radius(spec["directions"], r_lo=s["radius_low"], r_hi=s["radius_high"],
                              iters=s["radius_iters"], torque_limit=s["torque_limit"] if spec["limit"] else None,
                              **common)
        return {k: r[k] for k in ("radius", "bracket", "lo", "hi", "peak_torque")}
    limit = s["torque_limit"]
    g = peak_torque_grid(spec["directions"], radius_grid(s), usage_of=limit if isinstance(limit, (list, tuple))
                         else None, **common)
    out = dict(converged=g["converged"], peak_torque=g["peak_torque"], settle_time=g["settle_time"])
    if "limit_usage" in g:
        out["limit_usage"] = g["limit_usage"]
    return out


def _run_continuous_chunk(spec):
    """Continuous-time verdicts of a slice of the sampled starts (error-controlled integration)."""
    from .continuous import continuous_certificate

    s = spec["settings"]
    r = continuous_certificate(spec["e0"], spec["de0"], config="ftnsm", theta_switch=s["theta_switch"],
                               t_final=s["continuous_t_final"], tol=s["converge_tol"], bound=s["bound"], norm="max",
                               max_steps=s["continuous_max_steps"])
    rows = spec["e0"].shape[0]
    out = {k: np.asarray(r[k]) for k in ("settle_time", "peak_torque", "min_step", "steps")}
    out["wall_start"] = np.asarray(r["wall"], dtype=float)
    out["verdict"] = np.asarray(r["verdict"]).astype("<U12")
    out["status"] = np.asarray(r["status"]).astype("<U12")
    out["bound_time"] = np.broadcast_to(np.asarray(r["bound_time"], dtype=float), (rows,)).copy()
    return out


def _calibrate_band(config, settings):
    """Residual band of ||sigma||: 1.5 x its largest value over the second half of
    a run from the Table 1 case 1 state, or on a robot from its case's start (home,
    at rest); nan for controllers without sigma."""
    from ...simulate import simulate

    case = _case(dict(robot=settings.robot, scale_gains=settings.scale_gains, inertia=settings.inertia))
    setup = case.setup
    ctrl = _controller(config, setup.model, settings.theta_switch, case=case)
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
