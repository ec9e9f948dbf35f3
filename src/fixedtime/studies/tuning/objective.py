"""The tuning objective: settings, the seeded ensembles and the evaluation of one gain set.

Joint reducers (:func:`fixedtime.metrics.reduce_joints`): the RMS error of a
run is the norm over the joints of the per-joint RMS; peak |tau| and the torque
total variation are the max over the joints (the limits hold for every joint).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from ... import metrics as M
from ... import paper
from ..._validate import integer
from ...batch import simulate_batch
from ...controllers import registry
from ...controllers.factory import make_controller
from ...plants import TwoLinkArm

#: Score floor for a trial that breaks a limit or diverges [rad]; far above any feasible RMS.
PENALTY = 10.0
#: the controllers with a tuning search space, in the order ``tune --controller all`` runs them
#: (read from the registry at import; :func:`fixedtime.controllers.registry.tunable_names` is live)
TUNABLE = registry.tunable_names()
#: the reducer over joints of each per-run number
REDUCERS = {"rms": "norm", "peak": "max", "tv": "max"}


@dataclass(frozen=True)
class Limits:
    """Limits every controller must respect on every run of the ensemble.

    peak_torque : max |tau_i| over the whole run [N m]. Default 300: the paper's
        three designs peak at 275 (CTC), 40 (FTNSM) and 78 (ANFTSMC) N m on
        case 1, so all of them are admissible and the limit only rules out
        designs that need more than the largest one the paper itself used.
    chattering : total variation of tau_i per second over the window [N m/s].
        Default 50: about 2.5x the largest paper design (ANFTSMC, 21 N m/s on
        case 1; CTC 5.3, FTNSM 3.7), while a switching law that really
        chatters has hundreds to thousands.
    """

    peak_torque: float = 300.0
    chattering: float = 50.0

    def __post_init__(self):
        for name in ("peak_torque", "chattering"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ValueError(f"limit {name} must be a positive finite number, got {v!r}")
            object.__setattr__(self, name, float(v))


@dataclass(frozen=True)
class ObjectiveSpec:
    """Everything that defines the objective; stored with the study and checked on resume."""

    ensemble_size: int = 12
    seed: int = 0
    t_final: float = 10.0
    dt: float = 1e-3
    transient: float = 5.0
    q0_spread: float = 0.15
    param_spread: float = 0.2
    limits: Limits = Limits()
    robot: str | None = None
    #: with ``robot``: what a URDF link whose rotational inertia no body has gets
    #: (``PinocchioRobot``'s ``inertia``: "check" refuses the file, "balance" and
    #: "from-geometry" repair it)
    inertia: str = "check"

    def __post_init__(self):
        integer("ensemble_size", self.ensemble_size, minimum=1)
        integer("seed", self.seed)
        for name in ("t_final", "dt"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds, got {v!r}")
        from ...options import RunOptions

        RunOptions(dt=self.dt, t_final=self.t_final)  # the simulator's own rule: a whole number of steps
        if not 0 <= self.transient < self.t_final:
            raise ValueError(f"transient must satisfy 0 <= transient < t_final={self.t_final}, got {self.transient!r}")
        if not 0 <= self.q0_spread <= 1.0:
            raise ValueError(f"q0_spread must be in [0, 1] rad, got {self.q0_spread!r}")
        if not 0 <= self.param_spread < 1.2:
            raise ValueError(f"param_spread must be in [0, 1.2), got {self.param_spread!r}")
        if isinstance(self.limits, dict):
            object.__setattr__(self, "limits", Limits(**self.limits))
        if self.robot is not None and (not isinstance(self.robot, str) or not self.robot):
            raise ValueError(f"robot must be a robot name or URDF path (str) or None, got {self.robot!r}")
        from ...plants.pinocchio import INERTIA_MODES

        if self.inertia not in INERTIA_MODES:
            raise ValueError(f"inertia must be one of {', '.join(INERTIA_MODES)}, got {self.inertia!r}")
        if self.robot is None and self.inertia != "check":
            raise ValueError(f"inertia={self.inertia!r} applies to a robot only (it repairs a URDF's link inertias)")

    @property
    def window(self):
        return (float(self.transient), float(self.t_final))

    def as_dict(self):
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, d):
        d = dict(d)
        d["limits"] = Limits(**d.get("limits", {}))
        return cls(**d)

    def as_stored(self):
        """:meth:`as_dict` without ``robot`` when it is None and without ``inertia`` when it
        is "check", so that a study created before robots (or before the inertia option)
        existed resumes unchanged."""
        d = self.as_dict()
        if d.get("robot") is None:
            d.pop("robot", None)
        if d.get("inertia") == "check":
            d.pop("inertia", None)
        return d


# --- ensemble -------------------------------------------------------------------

@dataclass(frozen=True)
class Ensemble:
    """Seeded runs: initial positions q0 (B, 2) and true-plant parameter rows (B, 7)."""

    q0: np.ndarray
    plant_params: np.ndarray
    seed: int
    cases: np.ndarray = field(default=None)

    @property
    def size(self):
        return self.q0.shape[0]


def make_ensemble(size: int, seed: int, q0_spread: float = 0.15, param_spread: float = 0.2) -> Ensemble:
    """``size`` runs drawn with ``numpy.random.default_rng(seed)`` (see the module docstring)."""
    rng = np.random.default_rng(seed)
    cases = rng.integers(1, len(paper.CASES) + 1, size=size)
    q0 = np.array([paper.CASES[int(c)] for c in cases], dtype=float)
    q0 = q0 + rng.uniform(-q0_spread, q0_spread, size=q0.shape)
    nominal = TwoLinkArm.paper_nominal().params
    rows = []
    for _ in range(size):
        f = 1.2 + rng.uniform(-param_spread, param_spread, size=4)
        p = TwoLinkArm(type(nominal)(m1=nominal.m1 * f[0], m2=nominal.m2 * f[1], l1=nominal.l1, l2=nominal.l2,
                                     J1=nominal.J1 * f[2], J2=nominal.J2 * f[3], g=nominal.g))
        rows.append(p.kernel_spec()[1])
    return Ensemble(q0=q0, plant_params=np.array(rows), seed=int(seed), cases=cases)


def robot_setup(robot: str, inertia: str = "check"):
    """The robot case of a tuning study on ``robot`` (a name of
    :func:`~fixedtime.plants.pinocchio.available_robots` or a URDF path):
    :func:`fixedtime.robots.robot_case` with its defaults (model masses and
    inertias 10 % low, a 0.2 rad sinusoid around home, the per-joint
    disturbance); ``inertia``: the URDF's inertia mode (``PinocchioRobot``'s).
    Built on every call (milliseconds): the URDF file is read once per process while
    it stays the same (:func:`fixedtime.plants.pinocchio.load_urdf_cached`), so a file
    edited between two studies of one process is read again."""
    from ...robots import robot_case

    case = robot_case(robot, inertia=inertia)
    eff = np.asarray(case.plant.effort_limits, dtype=float)
    if not (np.isfinite(eff).all() and (eff > 0).all()):
        raise ValueError(f"robot {robot!r}: the URDF's effort limits must be positive and finite for every "
                         f"joint (they are the tuning's peak-torque limits), got {eff.tolist()}")
    return case


def make_robot_ensemble(robot: str, size: int, seed: int, q0_spread: float = 0.15,
                        param_spread: float = 0.2, inertia: str = "check") -> Ensemble:
    """``size`` runs on ``robot``: q0 = home plus a uniform offset (``q0_spread``
    rad per joint); the true plant is the URDF robot with every link mass scaled
    by one factor and every inertia by another, both uniform in
    ``1 +- param_spread`` (the controller's model stays at 0.9)."""
    rng = np.random.default_rng(seed)
    plant = robot_setup(robot, inertia).plant
    home = plant.home()
    q0 = home + rng.uniform(-q0_spread, q0_spread, size=(size, plant.n_dof))
    f = 1.0 + rng.uniform(-param_spread, param_spread, size=(size, 2))
    rows = [plant.scaled(mass=float(a), inertia=float(b)).tree_params() for a, b in f]
    return Ensemble(q0=q0, plant_params=np.array(rows), seed=int(seed), cases=np.zeros(size, dtype=int))


def objective_ensemble(spec: ObjectiveSpec) -> Ensemble:
    if spec.robot is not None:
        return make_robot_ensemble(spec.robot, spec.ensemble_size, spec.seed, spec.q0_spread, spec.param_spread,
                                   spec.inertia)
    return make_ensemble(spec.ensemble_size, spec.seed, spec.q0_spread, spec.param_spread)


def heldout_seed(spec: ObjectiveSpec) -> int:
    """Default seed of the held-out ensemble: never the objective's."""
    return spec.seed + 1_000_003


def heldout_ensemble(spec: ObjectiveSpec, size: int = 32, seed: int | None = None) -> Ensemble:
    s = heldout_seed(spec) if seed is None else int(seed)
    if s == spec.seed:
        raise ValueError(f"the held-out seed must differ from the objective's seed {spec.seed}")
    if spec.robot is not None:
        return make_robot_ensemble(spec.robot, size, s, spec.q0_spread, spec.param_spread, spec.inertia)
    return make_ensemble(size, s, spec.q0_spread, spec.param_spread)


# --- evaluation -----------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """One gain set on one ensemble. Per-run arrays have one entry per run."""

    score: float
    feasible: bool
    rms: np.ndarray        # sqrt(rms_1^2 + rms_2^2) over the window [rad] (inf: failed)
    peak: np.ndarray       # max_i peak |tau_i| [N m]
    tv: np.ndarray         # max_i tv_tau_i [N m/s]
    status: np.ndarray
    wall_time: float

    @property
    def size(self):
        return int(self.rms.shape[0])

    @property
    def worst_rms(self):
        return float(np.max(self.rms))

    @property
    def median_rms(self):
        return float(np.median(self.rms))

    @property
    def n_failed(self):
        return int(np.sum(self.status != "ok"))

    def violations(self, limits: Limits) -> dict:
        return {"failed": self.n_failed, "peak_torque": int(np.sum(self.peak > limits.peak_torque)),
                "chattering": int(np.sum(self.tv > limits.chattering))}


def score_runs(rms, peak, tv, status, limits: Limits):
    """(score, feasible) of per-run metrics; see the module docstring."""
    ok = status == "ok"
    bad_peak = np.where(ok, np.maximum(0.0, peak / limits.peak_torque - 1.0), 0.0)
    bad_tv = np.where(ok, np.maximum(0.0, tv / limits.chattering - 1.0), 0.0)
    feasible = bool(ok.all() and not bad_peak.any() and not bad_tv.any() and np.isfinite(rms).all())
    if feasible:
        return float(np.max(rms)), True
    excess = np.minimum(bad_peak, 10.0) + np.minimum(bad_tv, 10.0)
    return float(PENALTY * (1.0 + (~ok).mean()) + excess.mean()), False


def build_controller(controller: str, gains, model=None):
    """Controller ``controller`` with a gains dataclass or a flat {name: value}
    table, on ``model`` (default: the paper's nominal arm)."""
    cls = registry.lookup(controller)
    gcls = cls.GAINS
    model = TwoLinkArm.paper_nominal() if model is None else model
    if isinstance(gains, gcls):
        return cls(model=model, gains=gains)
    return make_controller(controller, model, dict(gains or {}))


def evaluate(controller: str, gains, ensemble: Ensemble, *, t_final: float, dt: float, window,
             limits: Limits = Limits(), robot: str | None = None, inertia: str = "check") -> Evaluation:
    """Run ``ensemble`` under ``controller`` with ``gains``; metrics only, never raises for a bad run.

    With ``robot`` the runs are that robot's case (:func:`robot_setup`) and the
    peak-torque limit of joint i is the URDF's effort limit of joint i: the
    returned ``peak`` is then max_i peak |tau_i| / effort_i (1 = at the limit)
    and ``limits.peak_torque`` is not used. ``inertia``: the URDF's inertia mode."""
    if robot is None:
        setup = paper.paper_case(1)
        model = None
    else:
        setup = robot_setup(robot, inertia)
        model = setup.model
    ctrl = build_controller(controller, gains, model)
    res = simulate_batch(setup.plant, ctrl, setup.reference, q0=ensemble.q0, dq0=np.zeros_like(ensemble.q0),
                         t_final=t_final, dt=dt, disturbance=setup.disturbance, plant_params=ensemble.plant_params,
                         window=tuple(window))
    with np.errstate(invalid="ignore", over="ignore"):
        rms = M.reduce_joints(res.rms_error, REDUCERS["rms"])
    rms = np.where(np.isfinite(rms) & (res.status == "ok"), rms, np.inf)
    peak_tau = res.peak_tau
    if robot is not None:
        peak_tau = peak_tau / np.asarray(setup.plant.effort_limits, dtype=float)
        limits = Limits(peak_torque=1.0, chattering=limits.chattering)
    peak = np.nan_to_num(M.reduce_joints(peak_tau, REDUCERS["peak"]), nan=np.inf)
    tv = np.nan_to_num(M.reduce_joints(res.tv_tau, REDUCERS["tv"]), nan=np.inf)
    score, feasible = score_runs(rms, peak, tv, res.status, limits)
    return Evaluation(score=score, feasible=feasible, rms=rms, peak=peak, tv=tv, status=res.status,
                      wall_time=res.wall_time)


