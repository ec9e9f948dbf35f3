"""Running the robustness sweeps (see the package docstring)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ... import metrics as M
from ... import paper
from ..._limits import check_run_size
from ..._validate import finite_float, integer, whole_steps
from ...batch import simulate_batch
from ...controllers.factory import make_controller

#: (label, controller name, settings) of the four compared variants.
VARIANTS = (
    ("CTC", "ctc", {}),
    ("ANFTSMC", "anftsmc", {}),
    ("FTNSM", "ftnsm", {}),
    ("FTNSM printed", "ftnsm", {"j_coeff": "printed"}),
)

#: A run whose RMS error exceeds this [rad] counts as failed.
RMS_FAIL = 0.1
#: A run whose RMS error exceeds this multiple of the variant's baseline counts as degraded.
DEGRADE_FACTOR = 2.0
#: Cut-off of the high-frequency torque RMS [Hz] (metrics.DEFAULT_CUTOFF).
HF_CUTOFF = M.DEFAULT_CUTOFF
#: the reducer over joints of each row metric (metrics.reduce_joints)
REDUCERS = {"rms": "norm", "peak": "max", "tv": "max", "hf": "norm"}

PARAM_GROUPS = {"all": ("m1", "m2", "J1", "J2"), "masses": ("m1", "m2"), "inertias": ("J1", "J2")}


@dataclass(frozen=True)
class SweepConfig:
    """What :func:`run_sweeps` runs; ``quick()`` is a seconds-long version for tests."""

    t_final: float = paper.T_FINAL
    dt: float = paper.DT
    window: tuple = (5.0, 30.0)
    case: int = 1
    seeds: int = 3
    torque_limits: tuple = (300.0, 200.0, 150.0, 100.0, 70.0, 60.0, 50.0, 45.0, 40.0, 35.0, 30.0, 20.0, 10.0,
                           5.0, 3.0)
    noise_q: tuple = (1e-5, 3e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2)
    noise_dq: tuple = (1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)
    quantization: tuple = (1e-5, 1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
    control_periods: tuple = (1e-3, 2e-3, 3e-3, 5e-3, 10e-3, 15e-3, 20e-3, 50e-3)
    param_scales: tuple = (0.25, 0.35, 0.5, 0.6, 0.7, 0.85, 1.0, 1.2, 1.4, 1.7, 2.0, 3.0, 4.0)
    factors: tuple = ("torque_limit", "noise_q", "noise_dq", "quantization", "control_period", "param_scale")
    #: a URDF robot (example-robot-data name or path) instead of the paper's arm: its
    #: :func:`fixedtime.robots.robot_case`, the controllers' robust terms scaled by kappa
    robot: str | None = None
    #: with ``robot``: what a URDF link whose rotational inertia no body has gets
    #: (:class:`~fixedtime.plants.pinocchio.PinocchioRobot`'s ``inertia``: ``"check"`` refuses
    #: the file, ``"balance"`` and ``"from-geometry"`` repair it)
    inertia: str = "check"

    @classmethod
    def quick(cls) -> "SweepConfig":
        return cls(t_final=3.0, window=(1.0, 3.0), seeds=2, torque_limits=(300.0, 20.0, 3.0),
                   noise_q=(1e-4, 1e-2), noise_dq=(1e-2, 1.0), quantization=(1e-3,),
                   control_periods=(1e-3, 10e-3), param_scales=(0.5, 1.0, 2.0))

    def __post_init__(self):
        finite_float("t_final", self.t_final, positive=True)
        finite_float("dt", self.dt, positive=True)
        if self.case not in paper.CASES:
            raise ValueError(f"case must be one of {sorted(paper.CASES)}, got {self.case!r}")
        integer("seeds", self.seeds, minimum=1)
        if self.robot is not None and (not isinstance(self.robot, str) or not self.robot):
            raise ValueError(f"robot must be a robot name or URDF path (str) or None, got {self.robot!r}")
        from ...plants.pinocchio import INERTIA_MODES

        if self.inertia not in INERTIA_MODES:
            raise ValueError(f"inertia must be one of {', '.join(INERTIA_MODES)}, got {self.inertia!r}")
        if self.robot is None and self.inertia != "check":
            raise ValueError(f"inertia={self.inertia!r} applies to a robot only (it repairs a URDF's link inertias)")
        unknown = set(self.factors) - set(FACTORS)
        if unknown:
            raise ValueError(f"unknown factor(s) {sorted(unknown)}; allowed: {', '.join(FACTORS)}")


@dataclass(frozen=True)
class Factor:
    key: str
    label: str          # axis label with unit
    unit: str
    log: bool
    harder: str         # "up": larger values are harsher, "down": smaller, "both"
    series: tuple = ("",)
    baseline_label: str = "no perturbation"
    note: str = ""


FACTORS = {
    "torque_limit": Factor("torque_limit", "torque limit L [N m] (every joint)", "N m", True, "down",
                           ("anti_windup=none", "anti_windup=freeze"), "no limit",
                           "applied torque clipped to [-L, L]; the controller keeps its unsaturated "
                           "command, 'freeze' stops the adaptation while a joint saturates"),
    "noise_q": Factor("noise_q", "std of the noise on measured q [rad]", "rad", True, "up",
                      baseline_label="noiseless"),
    "noise_dq": Factor("noise_dq", "std of the noise on measured dq [rad/s]", "rad/s", True, "up",
                       baseline_label="noiseless"),
    "quantization": Factor("quantization", "encoder resolution of q [rad]", "rad", True, "up",
                           baseline_label="exact q"),
    "control_period": Factor("control_period", "control period [s] (zero-order hold)", "s", True, "up",
                             ("no delay", "one-period delay"), "continuous-time control (hold='stage')"),
    "param_scale": Factor("param_scale", "true-plant parameter / nominal", "x", True, "both",
                          tuple(PARAM_GROUPS), "paper plant (1.2 x nominal)",
                          "the paper's own true plant is 1.2 x nominal in every parameter"),
}



def _stateless(name) -> bool:
    """Whether controller ``name`` has no state (on the paper's arm)."""
    from ...controllers.factory import make_controller

    return make_controller(name).n_state == 0

def _rows_from_batch(br, cfg, meta):
    rows = []
    red = REDUCERS
    for b in range(br.size):
        st = str(br.status[b])
        if st == "ok":
            hf = M.high_frequency_rms(M.trace(br.t, br.tau[b]), HF_CUTOFF, br.window, reduce=red["hf"])
        else:
            hf = math.nan
        row = dict(meta[b])
        row.update(status=st, t_stop=float(br.t_stop[b]),
                   rms=float(M.reduce_joints(br.rms_error[b], red["rms"])) if st == "ok" else math.inf,
                   rms_joints=[float(v) for v in br.rms_error[b]],
                   peak=float(M.reduce_joints(br.peak_tau[b], red["peak"])),
                   tv=float(M.reduce_joints(br.tv_tau[b], red["tv"])),
                   hf=float(hf))
        rows.append(row)
    return rows


def _controller(variant, model, base=None):
    label, name, settings = variant
    return make_controller(name, model, {**(base or {}).get(name, {}), **settings})


def _setup(cfg):
    """The case of the sweeps and the gain settings each controller starts from."""
    if cfg.robot is None:
        return paper.paper_case(cfg.case), {}
    from ...robots import robot_case, robust_gain_scale, scaled_gain_settings

    setup = robot_case(cfg.robot, inertia=cfg.inertia)  # the URDF read once per process (load_urdf_cached)
    kappa = robust_gain_scale(setup.plant, setup.model, setup.disturbance)
    return setup, {name: scaled_gain_settings(name, kappa) for name in dict.fromkeys(v[1] for v in VARIANTS)}


def _scaled_model(setup, names, s, robot):
    if robot is None:
        return setup.model.scaled(**{p: s for p in names})
    # the robot's link masses and/or rotational inertias (with the armature) relative to the model
    mass = s if "m1" in names else 1.0
    inertia = s if "J1" in names else 1.0
    return setup.model.scaled(mass=mass, inertia=inertia, armature=inertia)


def _batch(cfg, setup, variant, *, plants=None, seed=0, B=1, base=None, **opts):
    ctrl = _controller(variant, setup.model, base)
    q0 = np.tile(setup.q0, (B if plants is None else len(plants), 1))
    return simulate_batch(plants if plants is not None else setup.plant, ctrl, setup.reference,
                          q0=q0, dq0=np.zeros_like(q0), t_final=cfg.t_final, dt=cfg.dt,
                          disturbance=setup.disturbance, window=cfg.window, seed=seed, save_every=1,
                          **opts)


def _grid(cfg, key):
    """(series, value, simulate_batch options) for one factor."""
    out = []
    if key == "torque_limit":
        for aw in ("none", "freeze"):
            for L in cfg.torque_limits:
                out.append((f"anti_windup={aw}", L, dict(torque_limit=L, anti_windup=aw)))
    elif key in ("noise_q", "noise_dq"):
        for s in getattr(cfg, key):
            out.append(("", s, {key: s}))
    elif key == "quantization":
        for s in cfg.quantization:
            out.append(("", s, dict(quantization=s)))
    elif key == "control_period":
        for dly in (False, True):
            for cp in cfg.control_periods:
                out.append(("one-period delay" if dly else "no delay", cp,
                            dict(control_period=cp, delay=dly)))
    return out


def _job(cfg, variant, plants, seed, B, opts):
    """One batch of the sweep (a picklable unit of work for an executor)."""
    setup, base = _setup(cfg)
    return _batch(cfg, setup, variant, plants=plants, seed=seed, B=B, base=base, **opts)


def sweep_jobs(cfg: SweepConfig) -> list:
    """Every batch of the sweep as ``((cfg, variant, plants, seed, B, opts), meta rows, label)``."""
    setup, _ = _setup(cfg)
    if {"noise_q", "noise_dq"} & set(cfg.factors):
        # the largest batch of the sweep: one noise level, every seed (checked before any job runs)
        steps = whole_steps("t_final", cfg.t_final, "dt", cfg.dt)
        check_run_size(steps, setup.plant.n_dof, 2, save_every=0, runs=cfg.seeds,
                       what=f"a noise level's batch of seeds={cfg.seeds} runs")
    jobs = []
    for var in VARIANTS:
        jobs.append(((cfg, var, None, 0, 1, {}),
                     [dict(factor="baseline", series="", value=math.nan, variant=var[0], seed=0)], "baseline"))
    for key in cfg.factors:
        fac = FACTORS[key]
        if key == "param_scale":
            for var in VARIANTS:
                plants, meta = [], []
                for grp, names in PARAM_GROUPS.items():
                    for s in cfg.param_scales:
                        plants.append(_scaled_model(setup, names, s, cfg.robot))
                        meta.append(dict(factor=key, series=grp, value=float(s), variant=var[0], seed=0))
                jobs.append(((cfg, var, plants, 0, 1, {}), meta, f"{key}: {var[0]} ({len(plants)} runs)"))
        else:
            grid = _grid(cfg, key)
            B = cfg.seeds if key in ("noise_q", "noise_dq") else 1
            for j, (series, value, opts) in enumerate(grid):
                for var in VARIANTS:
                    if series == "anti_windup=freeze" and _stateless(var[1]):
                        continue  # a controller without state (CTC): freeze changes nothing
                    meta = [dict(factor=key, series=series, value=float(value), variant=var[0], seed=b)
                            for b in range(B)]
                    jobs.append(((cfg, var, None, 0, B, opts), meta,
                                 f"{key}: {j + 1}/{len(grid)} ({series + ', ' if series else ''}"
                                 f"{value:g} {fac.unit}), {var[0]}"))
    return jobs


def run_sweeps(cfg: SweepConfig | None = None, progress=None, executor=None) -> list:
    """Run the baseline and every factor of ``cfg`` for every variant; return rows.

    Each batch is one job: in this process (``executor=None``, each batch on
    the engine's batch threads) or all submitted at once to ``executor`` (a process pool,
    a Dask or Ray executor; a job whose worker dies is resubmitted). The rows
    come back in the same order either way."""
    from ...executors import map_chunks

    cfg = SweepConfig() if cfg is None else cfg
    if not isinstance(cfg, SweepConfig):
        raise TypeError(f"cfg must be a SweepConfig, got {type(cfg).__name__}")
    say = progress or (lambda msg: None)
    jobs = sweep_jobs(cfg)
    done = [0]

    def finished(i, _):
        done[0] += 1
        say(f"{done[0]}/{len(jobs)} {jobs[i][2]}")

    results = map_chunks(executor, _job, [j[0] for j in jobs], on_result=finished)
    rows = []
    for (_, meta, _), br in zip(jobs, results):
        rows += _rows_from_batch(br, cfg, meta)
    return rows


@dataclass
class RobustnessData:
    """Outcome of :func:`run`: the settings, one row per run (dicts with factor,
    series, value, variant, seed, status, t_stop, rms, rms_joints, peak, tv,
    hf) and the wall time [s]."""

    settings: SweepConfig
    rows: list
    wall_time: float


def run(settings: SweepConfig | None = None, *, executor=None, progress=None) -> RobustnessData:
    """Run every sweep of ``settings``, each batch in this process
    (``executor=None``) or on ``executor`` (see :func:`run_sweeps`).
    ``progress``: called with one line of text per finished batch."""
    t0 = time.perf_counter()
    rows = run_sweeps(settings, progress=progress, executor=executor)
    return RobustnessData(settings=SweepConfig() if settings is None else settings, rows=rows,
                          wall_time=time.perf_counter() - t0)
