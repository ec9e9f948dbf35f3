"""Running a certificate: settings -> chunks -> per-run arrays -> summary."""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict

import numpy as np

from ...executors import map_chunks
from ..._io import ensure_writable_dir, write_text
from .data import Certificate, limit_text  # noqa: F401  (re-exported)
from .chunks import _calibrate_band, _load_chunk, _run_chunk, _save_chunk, radius_grid
from .reduced import reduced_times
from .sampled import ladder_label, ladder_run, ray_directions
from .settings import SURFACES, CertifySettings, sample_initial_errors
from .verdicts import summarize

def bound_lines(n=2, gains=None):
    """{label: seconds} of the paper's bounds for ``n`` joints with ``gains``
    (an FTNSMGains; None: the Section 4 gains)."""
    from ... import bounds
    from ...controllers.ftnsm import FTNSMGains

    g = FTNSMGains() if gains is None else gains
    out = {"Theorem 1 (15)": float(bounds.theorem1_bound(g, n)[1]),
           "Remark 2 T_a": float(bounds.remark2_Ta(g, n)),
           "Remark 2 T_b printed": float(bounds.remark2_Tb(g, n, variant="printed")),
           "Remark 2 T_b derived": float(bounds.remark2_Tb(g, n, variant="derived"))}
    est = getattr(bounds, "settling_time_estimate", None)
    if est is not None:
        e = est(g, n)
        out["T_bar+T_sigma (reconstructed, min over l)"] = float(e["T_min"])
        out["T_bar+T_sigma (reconstructed, max over l)"] = float(e["T_max"])
        out["paper's T = T_bar+T_sigma claim"] = float(e.get("paper_T", 21.0))
    return out


def run(settings=None, *, executor=None, progress=None, chunk_dir=None, resume=False, threads=None,
        **kwargs) -> Certificate:
    """Run the certification and return a :class:`Certificate` (nothing but the
    chunks is written; see :func:`~.write.write`).

    ``settings``: a :class:`CertifySettings`, or give its fields as keywords
    (``samples=``, ``seed=``, ``t_final=``, ...). ``executor``: any
    ``concurrent.futures.Executor`` for the chunks (None: run them here, in
    order). ``chunk_dir``: folder where each chunk is saved as it finishes
    (None: keep them in memory only). ``resume``: reuse chunks already in
    ``chunk_dir`` that belong to the same settings. ``progress``: called as
    ``progress(done, total, label, seconds)`` after each chunk. ``threads``:
    the engine's batch threads each chunk uses (None: the process default,
    :func:`fixedtime.set_threads`; a process pool of w workers on c cores wants c // w).
    """
    if settings is None:
        settings = CertifySettings(**kwargs)
    elif kwargs:
        raise TypeError(f"give either settings or keyword fields, not both (got {sorted(kwargs)})")
    if not isinstance(settings, CertifySettings):
        raise TypeError(f"settings must be CertifySettings, got {type(settings).__name__}")
    from ...batch import check_executor

    check_executor(executor)
    if resume and chunk_dir is None:
        raise ValueError("resume needs a folder of saved chunks (chunk_dir=...)")
    if chunk_dir is not None:
        chunk_dir = ensure_writable_dir(chunk_dir)
    s = settings
    fp = s.fingerprint()
    n = s.n_joints
    e0, de0 = sample_initial_errors(s.samples, s.seed, s.low, s.high, n=n)
    sdict = asdict(s)

    # residual bands (cheap, deterministic; cached with the chunks)
    bands = {}
    band_file = chunk_dir / "sigma_bands.json" if chunk_dir else None
    if resume and band_file is not None and band_file.exists():
        cached = json.loads(band_file.read_text())
        if cached.get("fingerprint") == fp:
            bands = {k: float(v) for k, v in cached["bands"].items()}
    for c in s.configs:
        if c not in bands:
            bands[c] = s.sigma_band if s.sigma_band is not None else _calibrate_band(c, s)
    if band_file is not None:
        write_text(band_file, json.dumps({"fingerprint": fp, "bands": bands}, indent=1))

    B = s.closed_loop_samples
    specs = []
    for c in s.configs:
        for a in range(0, B, s.chunk_size):
            b = min(a + s.chunk_size, B)
            specs.append(dict(kind="closed", name=c, a=a, b=b, sigma_band=bands[c] if math.isfinite(bands[c])
                              else 1.0))
    for surf in SURFACES:
        for a in range(0, s.samples, s.reduced_chunk_size):
            specs.append(dict(kind="reduced", name=surf, a=a, b=min(a + s.reduced_chunk_size, s.samples)))
    specs += _part_specs(s)
    results = {}
    counters = {"computed": 0, "reused": 0, "done": 0}
    t0 = time.perf_counter()
    n_check_runs = s.dt_check_runs if s.dt_check_runs else 0
    # the estimate of the time left: the work of every chunk in RK4 steps, each phase by its
    # own size, so cheap reduced chunks and dear radius rungs do not count alike
    clock = _WorkClock(sum(chunk_work(sp, s) for sp in specs)
                       + len(s.configs) * chunk_work(dict(kind="dtcheck", a=0, b=n_check_runs), s))
    tell = _progress_caller(progress, clock)

    def key(sp):
        return f"{sp['kind']}_{sp['name']}_{sp['a']:06d}_{sp['b']:06d}"

    def meta(sp):
        return {"fingerprint": fp, "kind": sp["kind"], "name": sp["name"], "a": sp["a"], "b": sp["b"]}

    def run_specs(batch_specs, total):
        pending = []
        for sp in batch_specs:
            k = key(sp)
            if resume and chunk_dir is not None:
                got = _load_chunk(chunk_dir / f"{k}.npz", meta(sp))
                if got is not None:
                    results[k] = got
                    counters["reused"] += 1
                    counters["done"] += 1
                    clock.skip(chunk_work(sp, s))
                    continue
            full = dict(sp, settings=sdict, threads=threads, e0=e0[sp["a"]:sp["b"]], de0=de0[sp["a"]:sp["b"]])
            pending.append((k, sp, full))
        if counters["reused"] and progress:
            clock.start()
            tell(counters["done"], total, f"reused {counters['reused']} chunks from {chunk_dir}",
                 time.perf_counter() - t0)
        clock.start()

        def finish(k, sp, arrays):
            if chunk_dir is not None:
                _save_chunk(chunk_dir / f"{k}.npz", arrays, meta(sp))
            results[k] = arrays
            counters["computed"] += 1
            counters["done"] += 1
            clock.did(chunk_work(sp, s))
            if progress:
                tell(counters["done"], total, _label(sp, s), time.perf_counter() - t0)

        # in this process or on any executor; a chunk whose worker died is resubmitted
        map_chunks(executor, _run_chunk, [(full,) for _, _, full in pending],
                   on_result=lambda i, arrays: finish(pending[i][0], pending[i][1], arrays))

    n_check = s.dt_check_runs if s.dt_check_runs else 0
    total = len(specs) + (len(s.configs) if n_check else 0)
    run_specs(specs, total)

    data = {"e0": e0, "de0": de0, "closed_loop_samples": np.array(B)}
    for c in s.configs:
        parts = [results[key(sp)] for sp in specs if sp["kind"] == "closed" and sp["name"] == c]
        for fld in ("status", "t_stop", "conv", "sigma_time", "peak_tau", "max_error"):
            data[f"{c}/{fld}"] = (np.concatenate([p[fld] for p in parts]) if parts
                                  else np.zeros((0,) + ((len(s.tolerances),) if fld == "conv" else ())))
        if not math.isfinite(bands[c]):
            data[f"{c}/sigma_time"] = np.full(B, np.nan)
        if parts and all("peak_tau_joint" in p for p in parts):
            data[f"{c}/peak_tau_joint"] = np.concatenate([p["peak_tau_joint"] for p in parts])
        data[f"{c}/sigma_band"] = np.array(bands[c])
    for surf in SURFACES:
        parts = [results[key(sp)] for sp in specs if sp["kind"] == "reduced" and sp["name"] == surf]
        data[f"reduced_{surf}/time"] = np.concatenate([p["time"] for p in parts])
        data[f"reduced_{surf}/time_zero"] = np.concatenate([p["time_zero"] for p in parts])

    data.update(_part_data(s, specs, results, key))

    # re-run a few diverged runs at dt/10: numerical or real?
    if n_check:
        check_specs = []
        for c in s.configs:
            idx = np.nonzero(data[f"{c}/status"] != 0)[0][:n_check]
            check_specs.append((c, idx))
        chk = []
        for c, idx in check_specs:
            sp = dict(kind="dtcheck", name=c, a=0, b=int(idx.size), sigma_band=1.0)
            k = key(sp)
            got = _load_chunk(chunk_dir / f"{k}.npz", meta(sp)) if (resume and chunk_dir) else None
            if got is None and idx.size:
                full = dict(sp, settings=sdict, threads=threads, e0=e0[idx], de0=de0[idx])
                got = _run_chunk(full)
                if chunk_dir is not None:
                    _save_chunk(chunk_dir / f"{k}.npz", got, meta(sp))
                counters["computed"] += 1
                clock.did(chunk_work(sp, s))
                clock.skip(chunk_work(dict(sp, b=n_check_runs - int(idx.size)), s))
            else:
                clock.skip(chunk_work(dict(sp, b=n_check_runs), s))
                if got is not None:
                    counters["reused"] += 1
            counters["done"] += 1
            if progress:
                tell(counters["done"], total, f"dt/10 re-run of {idx.size} failed {c} runs",
                     time.perf_counter() - t0)
            data[f"{c}/dtcheck_index"] = idx
            data[f"{c}/dtcheck_status"] = (got["status"] if got is not None else np.zeros(0, np.int8))
            data[f"{c}/dtcheck_max_error"] = (got["max_error"] if got is not None else np.zeros(0))
            chk.append(c)

    bl = _bounds_of(s)
    extremes = _extreme_starts(s)
    summary = summarize(data, s, bl, bands, extremes)
    return Certificate(settings=s, data=data, summary=summary, bounds=bl,
                       computed_chunks=counters["computed"], reused_chunks=counters["reused"])


def certify(out=None, *, settings=None, executor=None, resume=False, progress=None, threads=None,
            figures=True, formats=None, **kwargs) -> Certificate:
    """Run the certification (:func:`run`) and, with ``out``, write the chunks
    (``out/chunks``), ``certificate.npz``, figures and ``CERTIFICATE.md`` into
    the folder ``out`` (:func:`~.write.write`; figures in each of ``formats``, default png
    and pdf). ``resume`` reuses the chunks
    already in ``out/chunks`` that belong to the same settings; the other
    arguments are those of :func:`run`."""
    from .write import write

    if resume and out is None:
        raise ValueError("resume needs an output folder (out=...)")
    chunk_dir = None
    if out is not None:
        folder = ensure_writable_dir(out)
        chunk_dir = folder / "chunks"
    cert = run(settings, executor=executor, progress=progress, chunk_dir=chunk_dir, resume=resume,
               threads=threads, **kwargs)
    if out is not None:
        write(cert, out, figures=figures, formats=formats)
    return cert


#: starts per chunk of the continuous-time part (each start is one adaptive integration)
CONTINUOUS_CHUNK = 4


def _part_specs(s):
    """Chunks of the three-part verdict: continuous-time starts, and per rung of the
    step ladder the survivable radius (unlimited and under the torque limit) and the
    peak-torque grid. Their results are saved and resumed like the closed-loop chunks."""
    out = []
    if s.radius_directions:
        dirs = ray_directions(s.radius_directions, seed=s.seed, n=s.n_joints)
        D = s.radius_directions
        for i, step in enumerate(s.radius_steps):
            base = dict(step=step, a=0, b=D, directions=dirs, limit=False)
            out.append(dict(base, kind="radius", name=f"step{i}"))
            if s.torque_limit is not None:
                out.append(dict(base, kind="radius", name=f"step{i}_limited", limit=True))
            out.append(dict(base, kind="grid", name=f"step{i}"))
    for a in range(0, s.continuous_samples, CONTINUOUS_CHUNK):
        out.append(dict(kind="continuous", name="ftnsm", a=a, b=min(a + CONTINUOUS_CHUNK, s.continuous_samples)))
    return out


#: the cost of one RK4 step of each phase relative to a closed-loop step (the reduced
#: dynamics integrate one scalar sliding variable; the continuous-time check takes
#: error-controlled steps, several evaluations each)
_PHASE_COST = {"closed": 1.0, "dtcheck": 1.0, "reduced": 0.05, "radius": 1.0, "grid": 1.0, "continuous": 6.0}


def chunk_work(sp, s) -> float:
    """The work of one chunk in closed-loop RK4 steps (runs x steps x the phase's cost)."""
    kind = sp["kind"]
    runs = sp["b"] - sp["a"]
    if kind in ("closed", "reduced"):
        steps = s.t_final / s.dt
    elif kind == "dtcheck":
        steps = s.t_final / (s.dt / 10)
    elif kind in ("radius", "grid"):
        dt = ladder_run(sp["step"], s.dt)[0]
        runs *= s.radius_iters if kind == "radius" else s.radius_grid
        steps = s.radius_t_final / dt
    else:  # continuous
        steps = s.continuous_t_final / s.dt
    return float(runs * steps * _PHASE_COST.get(kind, 1.0))


class _WorkClock:
    """Seconds left = the time per unit of work so far x the work left; None until a
    chunk has been computed in this process (reused chunks of a resumed run take no time
    and tell nothing of the rate)."""

    def __init__(self, total):
        self.total, self.done, self.skipped, self.t0 = float(total), 0.0, 0.0, None

    def start(self):
        if self.t0 is None:
            self.t0 = time.perf_counter()

    def skip(self, work):  # a reused chunk: no time, no longer left
        self.skipped += work

    def did(self, work):
        self.done += work

    def left(self):
        if self.t0 is None or self.done <= 0:
            return None
        rate = (time.perf_counter() - self.t0) / self.done
        return max(0.0, rate * (self.total - self.done - self.skipped))


def _progress_caller(progress, clock):
    """``progress(done, total, label, seconds)``, with ``left=`` (the seconds left by the
    work still to do, None while there is no estimate) for a callback that takes it."""
    if progress is None:
        return None
    import inspect

    try:
        takes_left = "left" in inspect.signature(progress).parameters
    except (TypeError, ValueError):
        takes_left = False
    if not takes_left:
        return progress
    return lambda done, total, label, seconds: progress(done, total, label, seconds, left=clock.left())


def _label(sp, s):
    if sp["kind"] in ("radius", "grid"):
        what = "peak-torque grid" if sp["kind"] == "grid" else (
            f"radius under {limit_text(s.torque_limit)}" if sp.get("limit") else "survivable radius")
        return f"{what}, {ladder_label(sp['step'], s.dt)}, {sp['b']} directions"
    return f"{sp['kind']} {sp['name']} runs {sp['a']}-{sp['b'] - 1}"


def _part_data(s, specs, results, key):
    """The per-run arrays of the three-part verdict, named for certificate.npz."""
    data = {}
    if s.radius_directions:
        data["radius/directions"] = ray_directions(s.radius_directions, seed=s.seed, n=s.n_joints)
        data["radius/steps"] = np.array([str(x) for x in s.radius_steps])
        data["radius/grid"] = radius_grid(asdict(s))
        for sp in specs:
            if sp["kind"] not in ("radius", "grid"):
                continue
            i = sp["name"].split("_")[0][4:]
            prefix = {"grid": "grid", "radius": "limited" if sp["limit"] else "sampled"}[sp["kind"]]
            for k, v in results[key(sp)].items():
                if k != "wall":
                    data[f"{prefix}_{i}/{k}"] = v
    parts = [results[key(sp)] for sp in specs if sp["kind"] == "continuous"]
    if parts:
        for k in parts[0]:
            if k != "wall":
                data[f"continuous/{k}"] = np.concatenate([p[k] for p in parts])
    return data


def _bounds_of(s):
    """The bound lines of a certificate: n = its joints, the FTNSM gains it runs."""
    if s.robot is None:
        return bound_lines()
    from .case import case_of, ftnsm_gains

    case = case_of(s.robot, s.scale_gains, s.inertia)
    return bound_lines(case.n, ftnsm_gains(case, s.theta_switch))


def _extreme_starts(s):
    """Reduced dynamics from very large starts along (1, ..., 1)/sqrt(n): does the time saturate?"""
    mags = np.array([1e2, 1e4, 1e6, 1e8])
    n = s.n_joints
    z0 = mags[:, None] * np.ones(n) / math.sqrt(n)
    out = {}
    for surf in SURFACES:
        _, T0 = reduced_times(z0, tolerances=s.tolerances, surface=surf, theta_switch=s.theta_switch)
        out[surf] = dict(zip(mags.tolist(), T0.tolist()))
    return out


