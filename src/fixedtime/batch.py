"""``simulate_batch``: thousands of closed-loop runs in one compiled kernel.

Runs differ in initial state, true-plant parameters, nominal-model parameters,
controller gains and option codes; by default each run returns metrics computed
inside the kernel (no trajectories kept), optionally trajectories decimated by
``save_every``. ``executor=`` splits the batch into chunks and runs them on any
``concurrent.futures.Executor`` (a process pool, a Dask ``Client.get_executor()``,
a Ray pool); results are gathered in order and are identical whichever runs them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from . import _extension
from ._validate import finite_float, float_array, integer, symmetric_psd
from .options import RunOptions
from .results import Result
from .simulate import prepare
from .status import Status

DEFAULT_TOLERANCES = (0.1, 0.01, 0.001)


@dataclass(frozen=True)
class BatchResult:
    """Outcome of ``simulate_batch`` (B runs, n joints, K tolerances).

    status (B,) : the :class:`~fixedtime.status.Status` values "ok" | "diverged" |
        "non-finite" (a string array); t_stop (B,) [s]
    rms_error, max_error (B, n) over ``window`` [rad] (inf for failed runs)
    convergence_time (B, K, n): first time after which |e_i| stays <= tolerance
        until the end (inf: never / failed) [s]
    effort (B, n): integral of tau_i^2 over the run (trapezoid) [N^2 m^2 s]
    peak_tau (B, n) [N m]; tv_tau (B, n): total variation of tau per second
        over ``window`` [N m / s]
    sigma_time (B,): first time after which ||sigma|| stays <= sigma_band
        (nan for controllers without a sliding variable)
    t, q, dq, tau, controller_state, q_ref, dq_ref, sigma_norm: trajectories
        when save_every > 0 (time-major per run: q is (B, S, n), sigma_norm is
        (B, S), -1 without a sliding variable), else None.
    """

    status: np.ndarray
    t_stop: np.ndarray
    rms_error: np.ndarray
    max_error: np.ndarray
    convergence_time: np.ndarray
    effort: np.ndarray
    peak_tau: np.ndarray
    tv_tau: np.ndarray
    sigma_time: np.ndarray
    tolerances: tuple
    window: tuple
    sigma_band: float
    wall_time: float
    t: np.ndarray | None = None
    q: np.ndarray | None = None
    dq: np.ndarray | None = None
    tau: np.ndarray | None = None
    controller_state: np.ndarray | None = None
    q_ref: np.ndarray | None = None
    dq_ref: np.ndarray | None = None
    sigma_norm: np.ndarray | None = None
    settings: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return self.status.shape[0]

    @property
    def ok(self) -> np.ndarray:
        return self.status == "ok"

    def run(self, b: int) -> Result:
        """Run ``b`` as a :class:`Result` (needs trajectories: save_every > 0); ``b`` counts
        from 0, or from the end when negative, as a Python index."""
        if self.q is None:
            raise ValueError("this batch kept no trajectories; pass save_every >= 1 to simulate_batch")
        B = self.status.shape[0]
        if isinstance(b, (bool, np.bool_)) or not isinstance(b, (int, np.integer)) or not -B <= b < B:
            raise IndexError(f"b must be a run index in [{-B}, {B}) (the batch holds {B} runs), got {b!r}")
        b = int(b)
        dt = self.t[1] - self.t[0] if self.t.size > 1 else 0.0
        # a run always keeps its initial sample, even one that failed in its first step
        keep = max(1, int(np.searchsorted(self.t, self.t_stop[b] + 1e-9 * max(dt, 1e-12), side="right")))
        st = Status.parse(str(self.status[b]))
        first = st is not Status.OK and self.t_stop[b] <= self.t[0]
        msg = st.message(t_stop=float(self.t_stop[b]), kept=keep, bound=float(self.settings.get("bound", np.inf)),
                         first_step=bool(first))
        return Result(t=self.t[:keep], q=self.q[b, :keep], message=msg, dq=self.dq[b, :keep], q_ref=self.q_ref[:keep],
                      dq_ref=self.dq_ref[:keep], tau=self.tau[b, :keep],
                      controller_state=self.controller_state[b, :keep], status=Status.parse(str(self.status[b])),
                      sigma_norm=self.sigma_norm[b, :keep],
                      t_stop=float(self.t_stop[b]), settings=self.settings)

    def to_pandas(self, **per_run):
        """One row per run (status, metrics, the batch's settings; ``per_run``
        arrays add columns); see :func:`fixedtime.interop.batch_to_pandas`."""
        from .interop import batch_to_pandas

        return batch_to_pandas(self, **per_run)


def _stack(name, items, getter):
    rows = [np.asarray(getter(x), dtype=np.float64) for x in items]
    shapes = {r.shape for r in rows}
    if len(shapes) != 1:
        raise ValueError(f"every {name} of a batch must have the same parameter layout, got shapes {shapes}")
    return np.ascontiguousarray(np.stack(rows))


def _pad_options(options, width):
    """Option codes from before an option was added (options are appended last,
    so the old codes keep their columns) gain the new options' defaults, code 0."""
    arr = np.asarray(options)
    if arr.ndim in (1, 2) and 0 < arr.shape[-1] < width and np.issubdtype(arr.dtype, np.integer):
        pad = [(0, 0)] * (arr.ndim - 1) + [(0, width - arr.shape[-1])]
        return np.pad(arr, pad)
    return options


def _check_discretization(c_tmpl, CO, setup):
    """Per-run option codes may ask for the implicit FTNSM although the template
    is explicit: the rules of the controller and of prepare() hold per run."""
    opts = list(getattr(c_tmpl, "OPTIONS", {}))
    if "discretization" not in opts:
        return
    j = opts.index("discretization")
    impl = np.flatnonzero(CO[:, j] == 1)
    if not impl.size:
        return
    from .simulate import IMPLICIT_NEEDS_SAMPLING

    if setup.hold == 0:
        raise ValueError(f"options row {impl[0]}: " + IMPLICIT_NEEDS_SAMPLING)
    u = opts.index("uv")
    printed = impl[CO[impl, u] == 1]
    if printed.size:
        raise ValueError(f"options row {printed[0]}: discretization='implicit' needs a monotone u_v, "
                         "uv='printed' is not (use uv='linear' or uv='corless')")


def _rows(name, arr, B, width, dtype=np.float64):
    arr = float_array(name, arr, f"({B}, {width}) (or ({width},) for every run)", dtype)
    if arr.ndim == 1:
        arr = np.broadcast_to(arr, (B, arr.shape[0]))
    if arr.shape != (B, width):
        raise ValueError(f"{name} must have shape ({B}, {width}) (or ({width},) for every run), got {arr.shape}")
    if dtype == np.float64 and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return np.ascontiguousarray(arr)


def simulate_batch(plant, controller, reference, *, q0, dq0=None, disturbance=None,
                   plant_params=None, model_params=None, gains=None, options=None, xc0=None,
                   window=(5.0, 30.0), tolerances=DEFAULT_TOLERANCES, sigma_band=0.01, save_every=0,
                   executor=None, chunk_size=None, check_gains=True, threads=None, **run_options) -> BatchResult:
    """Run B closed loops at once; B is the number of rows of ``q0``.

    ``plant`` and ``controller`` are templates (their compiled family and
    layout); per-run variation comes either from passing a sequence of B
    plants / B controllers of one family, or from arrays of their kernel
    parameters: ``plant_params`` (B, P) for the true plant, ``model_params``
    (B, P) for the controller's nominal model, ``gains`` (B, G) and ``options``
    (B, O) for the controller (``controller.gains_row()`` shows the layout of a
    gains row; the engine prepares the law's parameters, the constants derived from the
    gains among them, from each row).
    A 1-D array applies to every run. Robots
    (:class:`~fixedtime.plants.pinocchio.PinocchioRobot`) batch as the other
    compiled plants: a list of ``robot.scaled(mass=...)`` plants, or rows of
    their tree parameters (``robot.tree_params()``) that keep the robot's
    joints and vary its masses, inertias and armature. Run b uses the noise seed ``seed + b``,
    so it equals ``simulate(..., seed=seed + b)``.

    The run options (t_final, dt, t0, hold, control_period, delay,
    torque_limit, anti_windup, noise_q, noise_dq, quantization, seed, bound)
    are :class:`~fixedtime.options.RunOptions` fields, given as keywords as for
    :func:`~fixedtime.simulate.simulate` or as ``options=RunOptions(...)``
    (``options=`` given an array is the controllers' option codes, as before;
    to give both, pass the run options as keywords).

    ``window`` is clipped to the run; metrics are described in
    :class:`BatchResult`. Raw ``gains`` rows are checked against the gains
    dataclass rules (odd integers, orderings, positivity) unless
    ``check_gains=False``, which hands any finite values to the kernel (e.g. to
    study a deliberately unstable loop). ``executor``: any ``concurrent.futures.Executor``;
    the batch is split into chunks of ``chunk_size`` runs (None: sized from the
    cost of one run, :func:`fixedtime.executors.chunk_size_for`), a chunk whose
    worker died is resubmitted (:func:`fixedtime.executors.map_chunks`).
    ``threads``: without an executor, the batch runs in this process on that many
    threads (None: :func:`fixedtime.set_threads`, else the ``FIXEDTIME_THREADS``
    environment variable, else the CPUs this process may use); each run's result is
    the same bit for bit whatever the thread count. A chunk an executor runs uses
    one thread.
    """

    plants = list(plant) if isinstance(plant, (list, tuple)) else None
    ctrls = list(controller) if isinstance(controller, (list, tuple)) else None
    p_tmpl = plants[0] if plants else plant
    c_tmpl = ctrls[0] if ctrls else controller
    run_opts = None
    if isinstance(options, RunOptions):
        run_opts, options = options, None
    check_executor(executor)
    threads = _extension.get_threads() if threads is None else integer("threads", threads, minimum=1)
    save_every = integer("save_every", save_every)
    n = getattr(p_tmpl, "n_dof", "n")
    Q0 = float_array("q0", q0, f"(B, {n}) (one initial position per run and joint)")
    runs = Q0.shape[0] if Q0.ndim == 2 else 1
    setup = prepare(p_tmpl, c_tmpl, reference, disturbance=disturbance, options=run_opts, runs=max(runs, 1),
                    save_every=int(save_every), caller="simulate_batch", **run_options)
    n, N = setup.n, setup.N
    if Q0.ndim != 2 or Q0.shape[1] != n:
        raise ValueError(f"q0 must have shape (B, {n}), got {Q0.shape}")
    B = Q0.shape[0]
    if B < 1:
        raise ValueError("q0 must hold at least one run")
    Q0 = _rows("q0", Q0, B, n)
    DQ0 = np.zeros((B, n)) if dq0 is None else _rows("dq0", dq0, B, n)
    if not hasattr(p_tmpl, "kernel_spec") or not hasattr(c_tmpl.model, "kernel_spec"):
        raise TypeError("simulate_batch needs compiled plants (TwoLinkArm, NLinkPlanarArm, PinocchioRobot); "
                        "loop over simulate() for other plants")
    pcode, pp = p_tmpl.kernel_spec()
    mcode, mp = c_tmpl.model.kernel_spec()
    ccode, cg, co = c_tmpl.kernel_spec()
    if plants:
        if len(plants) != B:
            raise ValueError(f"got {len(plants)} plants for {B} runs")
        if plant_params is not None:
            raise ValueError("give either a sequence of plants or plant_params, not both")
        if any(p.kernel_spec()[0] != pcode for p in plants):
            raise ValueError("every plant of a batch must be of the same family")
        PP = _stack("plant", plants, lambda p: p.kernel_spec()[1])
    else:
        PP = _rows("plant_params", pp if plant_params is None else plant_params, B, pp.size)
    if ctrls:
        if len(ctrls) != B:
            raise ValueError(f"got {len(ctrls)} controllers for {B} runs")
        if gains is not None or options is not None or model_params is not None:
            raise ValueError("give either a sequence of controllers or gains/options/model_params arrays")
        if any(c.kernel_spec()[0] != ccode or type(c) is not type(c_tmpl) for c in ctrls):
            raise ValueError("every controller of a batch must be of the same kind")
        CG = _stack("controller gains", ctrls, lambda c: c.kernel_spec()[1])
        CO = np.ascontiguousarray(np.stack([c.kernel_spec()[2] for c in ctrls]).astype(np.int64))
        MP = _stack("controller model", ctrls, lambda c: c.model.kernel_spec()[1])
        XC = np.stack([c.initial_state() for c in ctrls]) if xc0 is None else xc0
    else:
        G = c_tmpl.gains_row().size  # the gains row; the engine prepares the law's parameters from it
        CG = _rows("gains", cg if gains is None else gains, B, G)
        CO = _rows("options", co if options is None else _pad_options(options, co.size), B, co.size,
                   dtype=np.int64)
        MP = _rows("model_params", mp if model_params is None else model_params, B, mp.size)
        XC = c_tmpl.initial_state() if xc0 is None else xc0
    nx = c_tmpl.n_state
    XC0 = _rows("xc0", XC, B, nx) if nx else np.zeros((B, 0))
    if nx and xc0 is not None:
        c_tmpl.check_state(XC0, "xc0")
    _check_params("plant_params", p_tmpl, PP)
    _check_params("model_params", c_tmpl.model, MP)
    if not ctrls and gains is not None:
        if check_gains:
            _check_gains(c_tmpl, CG)
    for j, (opt, allowed) in enumerate(getattr(c_tmpl, "OPTIONS", {}).items()):
        bad = np.flatnonzero((CO[:, j] < 0) | (CO[:, j] >= len(allowed)))
        if bad.size:
            raise ValueError(f"options[{bad[0]}, {j}] ({opt}) must be a code in 0..{len(allowed) - 1} "
                             f"({', '.join(allowed)}), got {CO[bad[0], j]}")
    _check_discretization(c_tmpl, CO, setup)
    tols = np.asarray(tolerances, dtype=np.float64).ravel()
    if tols.size == 0 or not np.isfinite(tols).all() or not (tols > 0).all():
        raise ValueError(f"tolerances must be positive finite numbers, got {tolerances!r}")
    sigma_band = finite_float("sigma_band", sigma_band, positive=True)
    if window is None:
        window = (setup.t0, setup.t0 + N * setup.dt)
    if isinstance(window, (str, bytes)) or not hasattr(window, "__len__") or len(window) != 2:
        raise ValueError(f"window must be a pair (start, end) of times [s] or None, got {window!r}")
    w0, w1 = (finite_float("window start", window[0]), finite_float("window end", window[1]))
    t_end = setup.t0 + N * setup.dt
    w1 = min(w1, t_end)
    if not w0 <= w1:
        raise ValueError(f"window {tuple(window)} holds no sample of a run ending at t={t_end:g} s")
    if chunk_size is not None:
        chunk_size = integer("chunk_size", chunk_size, minimum=1)  # None: sized by the cost of a run
    seeds = setup.seed + np.arange(B, dtype=np.int64)
    from .plants.tree import share_tree_model

    pcode, PP, mcode = share_tree_model(pcode, PP, mcode, MP)
    job = dict(pcode=pcode, mcode=mcode, ccode=ccode, n=n, nx=nx, setup=setup, tols=tols,
               w0=w0, w1=w1, sigma_band=sigma_band, save_every=int(save_every), threads=threads)
    arrays = dict(PP=PP, MP=MP, CG=CG, CO=CO, Q0=Q0, DQ0=DQ0, XC0=XC0, seeds=seeds)
    t_start = time.perf_counter()
    if executor is None:
        out = _run_chunk(job, arrays)
    else:
        from .executors import auto_chunk_size, map_chunks

        size = int(chunk_size) if chunk_size is not None else auto_chunk_size(executor, B, N, n)
        bounds = [(a, min(a + size, B)) for a in range(0, B, size)]
        job = dict(job, threads=1)
        parts = map_chunks(executor, _run_chunk, [(job, {k: v[a:b] for k, v in arrays.items()}) for a, b in bounds])
        out = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    wall = time.perf_counter() - t_start
    return _assemble(out, setup, tols, (w0, w1), sigma_band, wall, int(save_every), n,
                     initial=(Q0, DQ0, XC0))


def check_executor(executor):
    """``executor`` must be None or an object with the ``concurrent.futures.Executor``
    interface (a callable ``submit`` returning futures); a TypeError otherwise."""
    if executor is None:
        return
    from concurrent.futures import Executor

    if isinstance(executor, Executor):
        return
    if not callable(getattr(executor, "submit", None)):
        raise TypeError(f"executor must be None or a concurrent.futures.Executor (an object with submit(fn, "
                        f"*args) returning futures: a ProcessPoolExecutor, a Dask Client.get_executor(), ...), "
                        f"got {type(executor).__name__}")


def _check_rows(name, arr, check):
    """Run ``check(row)`` once per distinct row of ``arr`` (a 10,000-run batch
    usually has a handful), in run order; its error is re-raised naming the run."""
    rows, first = np.unique(arr, axis=0, return_index=True)
    for b, row in sorted(zip(first.tolist(), rows), key=lambda x: x[0]):
        try:
            check(row)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} row {b}: {exc}") from None


def _check_params(name, tmpl, arr):
    """Check kernel parameter rows of the built-in families as their constructors do.

    A kinematic-tree row must keep the template robot's structure (number of
    joints, parents, joint types, placements and axes): rows vary the inertial
    parameters (masses, first moments, inertias, armature) and gravity, as
    :meth:`~fixedtime.plants.pinocchio.PinocchioRobot.scaled` does."""
    from .plants import NLinkPlanarArm, TwoLinkArm, TwoLinkParams
    from .plants._compiled import PLANT_TREE

    tree = hasattr(tmpl, "kernel_spec") and tmpl.kernel_spec()[0] == PLANT_TREE
    if tree:
        ref = np.asarray(tmpl.kernel_spec()[1], dtype=np.float64)

    def check(row):
        if isinstance(tmpl, TwoLinkArm):
            TwoLinkParams(*row.tolist())
        elif isinstance(tmpl, NLinkPlanarArm):
            n = tmpl.n_dof
            if row[0] != n:
                raise ValueError(f"the first entry (number of links) must be {n}, got {row[0]!r}")
            NLinkPlanarArm(tuple(row[2:2 + n]), tuple(row[2 + n:2 + 2 * n]), tuple(row[2 + 2 * n:]), row[1])
        elif tree:
            _check_tree_row(row, ref)

    _check_rows(name, arr, check)


def _check_tree_row(row, ref):
    """A tree parameter row against its template ``ref`` (same size already)."""
    from .plants.tree import TREE_HEADER, TREE_STRIDE

    n = int(ref[0])
    if row[0] != ref[0]:
        raise ValueError(f"the first entry (number of joints) must be {n}, got {row[0]!r}")
    blocks = row[TREE_HEADER:].reshape(n, TREE_STRIDE)
    rblocks = ref[TREE_HEADER:].reshape(n, TREE_STRIDE)
    # parent, type, placement rotation and translation, axis: the robot's structure
    if not np.array_equal(blocks[:, :17], rblocks[:, :17]):
        k = int(np.flatnonzero((blocks[:, :17] != rblocks[:, :17]).any(axis=1))[0])
        raise ValueError(f"joint {k}: the structure (parent, type, placement, axis) differs from the "
                         "template robot's; rows may vary only masses, inertias, armature and gravity")
    for k in range(n):
        m = blocks[k, 17]
        if m < 0.0:
            raise ValueError(f"joint {k}: the body mass must be >= 0, got {m!r}")
        if blocks[k, 27] < 0.0:
            raise ValueError(f"joint {k}: the armature must be >= 0, got {blocks[k, 27]!r}")
        xx, xy, xz, yy, yz, zz = blocks[k, 21:27]
        Io = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
        if not symmetric_psd(Io):
            raise ValueError(f"joint {k}: the rotational inertia about the joint origin is not "
                             "positive semi-definite")


def _check_gains(tmpl, CG):
    """Rebuild the gains dataclass from each distinct raw row, so that a gains
    array obeys the same rules (odd integers, orderings, positivity) as the
    dataclass."""
    _check_rows("gains", CG, lambda row: type(tmpl.gains).from_array(row, tmpl.n_dof))


def _run_chunk(job, arrays):
    """Run one chunk of a batch (top level, so process pools can pickle it): on
    ``job["threads"]`` threads (one for a chunk an executor runs)."""

    setup = job["setup"]
    n, nx, N = job["n"], job["nx"], setup.N
    B = arrays["Q0"].shape[0]
    K = job["tols"].size
    se = job["save_every"]
    S = N // se + 1 if se > 0 else 0
    out = dict(metrics=np.zeros((B, _extension.metric_size(n, K))), status=np.zeros(B, dtype=np.int64),
               klast=np.zeros(B, dtype=np.int64))
    if se > 0:
        out.update(q=np.zeros((B, S, n)), dq=np.zeros((B, S, n)), tau=np.zeros((B, S, n)),
                   xc=np.zeros((B, S, nx)), sig=np.zeros((B, S)))
    f64 = np.float64
    rows = tuple(np.ascontiguousarray(arrays[k], dtype=f64) for k in ("PP", "MP", "CG")) \
        + (np.ascontiguousarray(arrays["CO"], dtype=np.int64),) \
        + tuple(np.ascontiguousarray(arrays[k], dtype=f64) for k in ("Q0", "DQ0")) \
        + (np.ascontiguousarray(arrays["XC0"] if nx else np.zeros((B, 1)), dtype=f64),
           np.ascontiguousarray(arrays["seeds"], dtype=np.int64))
    settings = _extension.run_settings(setup, save_every=se, metrics=True, window=(job["w0"], job["w1"]),
                                  tols=job["tols"], sigma_band=job["sigma_band"])
    _extension.run_rows((job["pcode"], job["mcode"], job["ccode"]), n, nx, rows, _extension.grid_of(setup), settings, out,
                   threads=job.get("threads", 1))
    res = dict(OM=out["metrics"], status=out["status"], klast=out["klast"])
    if se > 0:
        res.update(OQ=out["q"], ODQ=out["dq"], OTAU=out["tau"], OXC=out["xc"], OSIG=out["sig"])
    return res


def _assemble(out, setup, tols, window, sigma_band, wall, se, n, initial=None):
    OM = out["OM"]
    K = tols.size
    B = OM.shape[0]
    status = np.array([Status.from_code(s).value for s in out["status"]])
    base = 2 * n + K * n
    traj = {}
    if se > 0:
        S = out["OQ"].shape[1]
        idx = np.arange(S) * se
        traj = dict(t=setup.t0 + idx * setup.dt, q=out["OQ"], dq=out["ODQ"], tau=out["OTAU"],
                    controller_state=out["OXC"], q_ref=setup.ref_q[2 * idx], dq_ref=setup.ref_dq[2 * idx],
                    sigma_norm=out["OSIG"])
    # a run that failed in its first step reports t_stop = t0 (klast = -1 in the kernel)
    t_stop = np.maximum(OM[:, base + 3 * n + 1], setup.t0)
    if se > 0 and initial is not None:
        first = np.flatnonzero(np.asarray(out["klast"]) < 0)
        if first.size:
            Q0, DQ0, XC0 = initial
            for name, arr in (("q", Q0), ("dq", DQ0), ("controller_state", XC0)):
                traj[name][first, 0] = arr[first]
            traj["tau"][first, 0] = np.nan
            traj["sigma_norm"][first, 0] = np.nan
    return BatchResult(status=status, t_stop=t_stop,
                       rms_error=OM[:, :n].copy(), max_error=OM[:, n:2 * n].copy(),
                       convergence_time=OM[:, 2 * n:base].reshape(B, K, n).copy(),
                       effort=OM[:, base:base + n].copy(), peak_tau=OM[:, base + n:base + 2 * n].copy(),
                       tv_tau=OM[:, base + 2 * n:base + 3 * n].copy(), sigma_time=OM[:, base + 3 * n].copy(),
                       tolerances=tuple(tols.tolist()), window=tuple(window), sigma_band=sigma_band,
                       wall_time=wall, settings=setup.settings, **traj)
