"""Gain tuning: a robust, limit-constrained objective searched with Optuna.

The paper (Remark 3) picked its gains by trial and error. This module tunes
every controller the same way, so that they can be compared at their best:

* **Ensemble** (:func:`make_ensemble`): B seeded runs; each starts from one of
  the Table 1 initial states plus a uniform offset (``q0_spread`` rad per
  joint) and runs on a true plant whose m1, m2, J1, J2 are the nominal values
  times independent factors uniform in ``1.2 +- param_spread`` (the paper's
  true plant is exactly 1.2 x nominal). The controllers keep the paper's
  nominal model; the disturbance is (26).
* **Objective** (:func:`evaluate`): the whole ensemble runs in one
  :func:`fixedtime.simulate_batch` call (metrics only). The score is the
  worst run's RMS tracking error, ``sqrt(rms_1^2 + rms_2^2)`` over the window
  ``[transient, t_final]``, provided every run stays finite and within the
  shared :class:`Limits` (peak |tau_i| over the whole run, and chattering =
  total variation of tau_i per second over the window). Otherwise the score is
  ``PENALTY`` plus a measure of how badly the limits were broken, so the
  samplers are steered back to the feasible set instead of crashing.
* **Search** (:func:`tune`): Optuna's CMA-ES (default) or TPE sampler over the
  controller's search space (``fixedtime.controllers.spaces``). The study is
  stored in a database (default ``sqlite:///DIR/study.db``): killing the
  command and running it again continues the same study; a shared database
  URL (PostgreSQL, MySQL) lets several machines work on one study. The first
  trial of a new study is the paper's gain set.
* **Comparison** (:func:`compare`): paper versus tuned gains for every tuned
  controller, on the paper's case 1 (30 s) and on a held-out ensemble drawn
  with another seed; writes a table, a figure and ``SUMMARY.md``.

Optuna is an optional dependency: ``pip install 'fixedtime[tune]'``.
"""

from __future__ import annotations

import json
import math
import time
import tomllib
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from . import paper
from ._io import ensure_writable_dir, write_text
from .batch import simulate_batch
from .controllers.factory import CONTROLLERS, make_controller
from .controllers.spaces import search_space
from .plants import TwoLinkArm

#: Two tuned controllers whose errors differ by less than this factor are called "on par" in SUMMARY.md:
#: the objective and held-out ensembles (same distribution, other seeds) already differ by ~2-30 %.
ON_PAR = 1.25
#: Score floor for a trial that breaks a limit or diverges [rad]; far above any feasible RMS.
PENALTY = 10.0
SAMPLERS = ("cmaes", "tpe")
TUNABLE = ("ftnsm", "anftsmc", "ctc")


def _optuna():
    try:
        import optuna
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("gain tuning needs Optuna: pip install 'fixedtime[tune]'") from exc
    return optuna


# --- settings -------------------------------------------------------------------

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

    def __post_init__(self):
        if isinstance(self.ensemble_size, bool) or not isinstance(self.ensemble_size, (int, np.integer)) \
                or self.ensemble_size < 1:
            raise ValueError(f"ensemble_size must be a positive integer, got {self.ensemble_size!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        for name in ("t_final", "dt"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number of seconds, got {v!r}")
        if not 0 <= self.transient < self.t_final:
            raise ValueError(f"transient must satisfy 0 <= transient < t_final={self.t_final}, got {self.transient!r}")
        if not 0 <= self.q0_spread <= 1.0:
            raise ValueError(f"q0_spread must be in [0, 1] rad, got {self.q0_spread!r}")
        if not 0 <= self.param_spread < 1.2:
            raise ValueError(f"param_spread must be in [0, 1.2), got {self.param_spread!r}")
        if isinstance(self.limits, dict):
            object.__setattr__(self, "limits", Limits(**self.limits))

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


def objective_ensemble(spec: ObjectiveSpec) -> Ensemble:
    return make_ensemble(spec.ensemble_size, spec.seed, spec.q0_spread, spec.param_spread)


def heldout_seed(spec: ObjectiveSpec) -> int:
    """Default seed of the held-out ensemble: never the objective's."""
    return spec.seed + 1_000_003


def heldout_ensemble(spec: ObjectiveSpec, size: int = 32, seed: int | None = None) -> Ensemble:
    s = heldout_seed(spec) if seed is None else int(seed)
    if s == spec.seed:
        raise ValueError(f"the held-out seed must differ from the objective's seed {spec.seed}")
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


def build_controller(controller: str, gains):
    """Controller ``controller`` with a gains dataclass or a flat {name: value} table."""
    cls, gcls = CONTROLLERS[controller]
    if isinstance(gains, gcls):
        return cls(model=TwoLinkArm.paper_nominal(), gains=gains)
    return make_controller(controller, TwoLinkArm.paper_nominal(), dict(gains or {}))


def evaluate(controller: str, gains, ensemble: Ensemble, *, t_final: float, dt: float, window,
             limits: Limits = Limits()) -> Evaluation:
    """Run ``ensemble`` under ``controller`` with ``gains``; metrics only, never raises for a bad run."""
    setup = paper.paper_case(1)
    ctrl = build_controller(controller, gains)
    res = simulate_batch(setup.plant, ctrl, setup.reference, q0=ensemble.q0, dq0=np.zeros_like(ensemble.q0),
                         t_final=t_final, dt=dt, disturbance=setup.disturbance, plant_params=ensemble.plant_params,
                         window=tuple(window))
    with np.errstate(invalid="ignore", over="ignore"):
        rms = np.sqrt(np.sum(res.rms_error ** 2, axis=1))
    rms = np.where(np.isfinite(rms) & (res.status == "ok"), rms, np.inf)
    peak = np.nan_to_num(res.peak_tau.max(axis=1), nan=np.inf)
    tv = np.nan_to_num(res.tv_tau.max(axis=1), nan=np.inf)
    score, feasible = score_runs(rms, peak, tv, res.status, limits)
    return Evaluation(score=score, feasible=feasible, rms=rms, peak=peak, tv=tv, status=res.status,
                      wall_time=res.wall_time)


# --- gains files ----------------------------------------------------------------

def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_gains_toml(path, controller: str, gains: dict, comment: str = "") -> Path:
    """A flat TOML table: ``controller = "..."`` then gain name = value."""
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines.append(f"controller = {_toml_value(controller)}")
    for k, v in gains.items():
        lines.append(f"{k} = {_toml_value(v)}")
    write_text(path, "\n".join(lines) + "\n")
    return Path(path)


def read_gains_toml(path, controller: str | None = None):
    """(controller, {gain: value}) from a gains file written by :func:`write_gains_toml`.

    The file must be a flat table; ``controller`` (if given) must match its
    ``controller`` key. Values are checked by building the controller."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"gains file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"gains file {str(path)!r} is not valid TOML: {exc}") from exc
    name = data.pop("controller", controller)
    if name is None:
        raise ValueError(f"gains file {str(path)!r} has no 'controller' key; add e.g. controller = \"ftnsm\"")
    if name not in CONTROLLERS:
        raise ValueError(f"gains file {str(path)!r}: unknown controller {name!r}; available: {', '.join(CONTROLLERS)}")
    if controller is not None and name != controller:
        raise ValueError(f"gains file {str(path)!r} holds {name} gains, not {controller}; pass --controller {name}")
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ValueError(f"gains file {str(path)!r} must be a flat table of gain = value; nested tables: {nested}")
    gains = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    build_controller(name, gains)  # raises ValueError naming a bad gain
    return name, gains


# --- the study ------------------------------------------------------------------

@dataclass
class TuneResult:
    controller: str
    study_name: str
    storage: str
    n_complete: int
    best_value: float
    best_feasible: bool
    best_gains: dict
    files: dict
    trial_time: float  # median wall time of the trials of this call [s]


def _storage(optuna, url, attempts=5):
    if url.startswith(("sqlite:", "postgresql", "mysql")):
        from sqlalchemy.exc import DBAPIError

        for k in range(attempts):
            try:
                return optuna.storages.RDBStorage(url, heartbeat_interval=5, grace_period=30)
            except DBAPIError as exc:
                # workers started together on a fresh database race to create its tables; the
                # loser sees "already exists" / a duplicate key and finds the schema on a retry
                msg = str(exc).lower()
                if k == attempts - 1 or not ("already exists" in msg or "duplicate" in msg):
                    raise
                time.sleep(0.5 * (k + 1))
    return url


def _make_sampler(optuna, name, space, seed):
    if name not in SAMPLERS:
        raise ValueError(f"sampler must be one of {'|'.join(SAMPLERS)}, got {name!r}")
    if name == "cmaes":
        try:
            import cmaes  # noqa: F401
        except ImportError as exc:  # pragma: no cover
            raise ImportError("the CMA-ES sampler needs the 'cmaes' package: pip install 'fixedtime[tune]'") from exc
        x0 = space.encode(space.gains_class())
        return optuna.samplers.CmaEsSampler(x0=x0, seed=seed, warn_independent_sampling=False)
    return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10)


def _print(msg):
    print(msg, flush=True)


def tune(controller: str, *, trials: int = 200, out="tune-out", storage: str | None = None,
         study_name: str | None = None, sampler: str = "cmaes", spec: ObjectiveSpec = ObjectiveSpec(),
         progress=_print) -> TuneResult:
    """Run (or continue) the study of ``controller`` until it holds ``trials`` complete trials.

    Writes into ``out``: ``study.db`` (default storage), ``best_gains_<controller>.toml``,
    ``study_<controller>.json`` (objective settings and best trial) and
    ``history_<controller>.png``. ``progress`` gets one line per trial (None: silent)."""
    optuna = _optuna()
    if controller not in TUNABLE:
        raise ValueError(f"controller must be one of {'|'.join(TUNABLE)}, got {controller!r}")
    if isinstance(trials, bool) or not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    if not isinstance(spec, ObjectiveSpec):
        raise TypeError(f"spec must be an ObjectiveSpec, got {type(spec).__name__}")
    out = ensure_writable_dir(out)
    url = storage or f"sqlite:///{(out / 'study.db').resolve()}"
    name = study_name or f"tune-{controller}"
    space = search_space(controller)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():  # heartbeat is "experimental", CmaEsSampler(x0=) "deprecated": both work
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        warnings.simplefilter("ignore", FutureWarning)
        study = optuna.create_study(study_name=name, storage=_storage(optuna, url), direction="minimize",
                                    sampler=_make_sampler(optuna, sampler, space, spec.seed), load_if_exists=True)
    attrs = study.user_attrs
    want = {"controller": controller, "objective": spec.as_dict()}
    if "objective" in attrs:
        diff = [k for k in want["objective"] if attrs["objective"].get(k) != want["objective"][k]]
        if attrs.get("controller") != controller:
            raise ValueError(f"study {name!r} in {url} tunes {attrs.get('controller')}, not {controller}; "
                             "pass another --study")
        if diff:
            raise ValueError(f"study {name!r} in {url} was created with other objective settings ({', '.join(diff)}: "
                             f"{ {k: attrs['objective'].get(k) for k in diff} }); rerun with those or pass another --study")
    else:
        for k, v in want.items():
            study.set_user_attr(k, v)
    ens = objective_ensemble(spec)
    COMPLETE = optuna.trial.TrialState.COMPLETE
    done = len(study.get_trials(deepcopy=False, states=(COMPLETE,)))
    if done == 0 and not study.get_trials(deepcopy=False):
        # skip_if_exists: a worker starting at the same moment may have enqueued them already
        study.enqueue_trial(space.encode(space.gains_class()), user_attrs={"start": "paper gains"},
                            skip_if_exists=True)
    times = []

    def objective(trial):
        params = space.suggest(trial)
        t0 = time.perf_counter()
        try:
            gains = space.gains(params)
            ev = evaluate(controller, gains, ens, t_final=spec.t_final, dt=spec.dt, window=spec.window,
                          limits=spec.limits)
        except ValueError as exc:  # an invalid gain set is penalised, not fatal
            trial.set_user_attr("error", str(exc))
            return 3 * PENALTY
        times.append(time.perf_counter() - t0)
        trial.set_user_attr("feasible", ev.feasible)
        trial.set_user_attr("worst_rms", ev.worst_rms if math.isfinite(ev.worst_rms) else None)
        trial.set_user_attr("peak", float(np.max(ev.peak)) if np.isfinite(ev.peak).all() else None)
        trial.set_user_attr("tv", float(np.max(ev.tv)) if np.isfinite(ev.tv).all() else None)
        trial.set_user_attr("violations", ev.violations(spec.limits))
        return ev.score

    mine = []  # trials this process completed (other workers may share the study)

    def report(study_, trial):
        if trial.state == COMPLETE:
            mine.append(trial.number)
        if progress is None or trial.state != COMPLETE:
            return
        n = len(study_.get_trials(deepcopy=False, states=(COMPLETE,)))
        ua = trial.user_attrs
        tag = "ok" if ua.get("feasible") else ("invalid" if "error" in ua else
                                               "penalised " + ",".join(k for k, v in ua.get("violations", {}).items() if v))
        dt_ = f"{times[-1]:.2f} s" if times else ""
        progress(f"[{controller}] trial {trial.number:4d} (this worker {len(mine)}, study {n}/{trials})  "
                 f"score {trial.value:.4g}  {tag:<22s} "
                 f"best {study_.best_value:.4g} (trial {study_.best_trial.number})  {dt_}")

    remaining = trials - done
    if remaining > 0:
        if progress is not None:
            progress(f"[{controller}] study {name!r} in {url}: {done} complete trials, running {remaining} more "
                     f"(sampler {sampler}, ensemble {spec.ensemble_size} x {spec.t_final:g} s at dt={spec.dt:g} s)")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            study.optimize(objective, n_trials=remaining, callbacks=[
                optuna.study.MaxTrialsCallback(trials, states=(COMPLETE,)), report], gc_after_trial=False)
    elif progress is not None:
        progress(f"[{controller}] study {name!r} already holds {done} complete trials (>= {trials}); nothing to run")
    return _write_study_outputs(study, controller, space, spec, out, url, times)


def _write_study_outputs(study, controller, space, spec, out, url, times):
    optuna = _optuna()
    trials = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    best = study.best_trial
    gains = space.gain_settings(best.params)
    feasible = bool(best.user_attrs.get("feasible", False))
    comment = (f"best of {len(trials)} trials of study {study.study_name!r} (trial {best.number}); "
               f"objective {best.value:.6g} = worst-case RMS error [rad]" + ("" if feasible else
                                                                          " -- INFEASIBLE: breaks a limit") +
               f"\nensemble {spec.ensemble_size} runs, seed {spec.seed}, {spec.t_final:g} s, window "
               f"[{spec.transient:g}, {spec.t_final:g}] s, limits peak {spec.limits.peak_torque:g} N m, "
               f"chattering {spec.limits.chattering:g} N m/s")
    files = {"gains": out / f"best_gains_{controller}.toml", "study": out / f"study_{controller}.json",
             "history": out / f"history_{controller}.png"}
    write_gains_toml(files["gains"], controller, gains, comment)
    meta = {"controller": controller, "study": study.study_name, "storage": url, "objective": spec.as_dict(),
            "n_complete": len(trials), "best_trial": best.number, "best_value": best.value,
            "best_feasible": feasible, "best_params": best.params, "best_gains": gains,
            "median_trial_time_s": float(np.median(times)) if times else None}
    write_text(files["study"], json.dumps(meta, indent=2) + "\n")
    plot_history(trials, controller, files["history"])
    return TuneResult(controller=controller, study_name=study.study_name, storage=url, n_complete=len(trials),
                      best_value=float(best.value), best_feasible=feasible, best_gains=gains, files=files,
                      trial_time=float(np.median(times)) if times else float("nan"))


def plot_history(trials, controller, path):
    """Score per trial (feasible / penalised) and the best so far."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    num = np.array([t.number for t in trials])
    val = np.array([t.value for t in trials])
    feas = np.array([bool(t.user_attrs.get("feasible", False)) for t in trials])
    order = np.argsort(num)
    num, val, feas = num[order], val[order], feas[order]
    fig, ax = plt.subplots(figsize=(7, 4.8))
    if feas.any():
        ax.semilogy(num[feas], val[feas], "o", ms=3, color="C0", label="feasible trial: worst-case RMS")
        best = np.minimum.accumulate(np.where(feas, val, np.inf))
        ok = np.isfinite(best)
        ax.semilogy(num[ok], best[ok], "-", color="C3", lw=2, label="best so far")
        top = np.max(val[feas])
    else:
        top = 1.0
    if (~feas).any():
        ax.semilogy(num[~feas], np.full((~feas).sum(), top * 1.5), "x", ms=4, color="0.5",
                    label="penalised (limit broken / diverged), drawn at top")
    paper_trials = [t for t in trials if t.user_attrs.get("start") == "paper gains"]
    for t in paper_trials:
        y = t.value if t.user_attrs.get("feasible") else top * 1.5
        ax.semilogy([t.number], [y], "s", ms=8, mfc="none", mec="k",
                    label="paper gains" + ("" if t.user_attrs.get("feasible") else " (break a limit)"))
    ax.set_xlabel("trial")
    ax.set_ylabel("worst-case RMS error over the ensemble [rad]")
    ax.set_title(f"{controller}: optimisation history ({len(trials)} trials)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    fig.tight_layout()
    from ._io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


# --- comparison -----------------------------------------------------------------

def _case1(controller, gains, limits):
    """Paper case 1 for 30 s: (metrics dict, trajectory Result)."""
    from .simulate import simulate

    setup = paper.paper_case(1)
    ctrl = build_controller(controller, gains)
    res = simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, t_final=paper.T_FINAL,
                   dt=paper.DT, disturbance=setup.disturbance)
    ens = Ensemble(q0=setup.q0[None].copy(), plant_params=setup.plant.kernel_spec()[1][None].copy(), seed=-1)
    ev = evaluate(controller, gains, ens, t_final=paper.T_FINAL, dt=paper.DT, window=(5.0, paper.T_FINAL),
                  limits=limits)
    return ev, res


def compare(out, *, heldout_size: int = 32, heldout_seed_: int | None = None, progress=_print) -> dict:
    """Paper vs tuned gains for every ``best_gains_<c>.toml`` in ``out``; writes
    ``comparison.md``, ``comparison.json``, ``comparison.png`` and ``SUMMARY.md``."""
    out = Path(out)
    if not out.is_dir():
        raise FileNotFoundError(f"tuning folder {str(out)!r} does not exist")
    found = [c for c in TUNABLE if (out / f"best_gains_{c}.toml").is_file() and (out / f"study_{c}.json").is_file()]
    if not found:
        raise FileNotFoundError(f"no best_gains_<controller>.toml with its study_<controller>.json in {str(out)!r}; "
                                "run fixedtime tune first")
    metas = {c: json.loads((out / f"study_{c}.json").read_text()) for c in found}
    specs = {c: ObjectiveSpec.from_dict(m["objective"]) for c, m in metas.items()}
    spec = specs[found[0]]
    unfair = [c for c in found if specs[c] != spec]
    if unfair:
        raise ValueError(f"studies in {str(out)!r} used different objectives ({', '.join(unfair)} differ from "
                         f"{found[0]}); a fair comparison needs the same ensemble, horizon and limits")
    held = heldout_ensemble(spec, heldout_size, heldout_seed_)
    rows = {}
    for c in found:
        tuned = read_gains_toml(out / f"best_gains_{c}.toml", c)[1]
        for label, g in (("paper", {}), ("tuned", tuned)):
            if progress:
                progress(f"[compare] {c} {label}: case 1 and held-out ensemble ({held.size} runs, seed {held.seed})")
            e1, res = _case1(c, g, spec.limits)
            eh = evaluate(c, g, held, t_final=spec.t_final, dt=spec.dt, window=spec.window, limits=spec.limits)
            eo = evaluate(c, g, objective_ensemble(spec), t_final=spec.t_final, dt=spec.dt, window=spec.window,
                          limits=spec.limits)
            rows[(c, label)] = dict(case1=e1, heldout=eh, objective=eo, result=res, gains=g)
    table = _comparison_table(rows, found, spec, held)
    data = {f"{c}/{label}": {
        "gains": r["gains"],
        "case1": {"rms": r["case1"].worst_rms, "peak": float(r["case1"].peak[0]), "tv": float(r["case1"].tv[0]),
                  "feasible": r["case1"].feasible, "status": str(r["case1"].status[0])},
        "heldout": {"worst_rms": r["heldout"].worst_rms, "median_rms": r["heldout"].median_rms,
                    "peak": float(np.max(r["heldout"].peak)), "tv": float(np.max(r["heldout"].tv)),
                    "feasible": r["heldout"].feasible, "violations": r["heldout"].violations(spec.limits)},
        "objective": {"score": r["objective"].score, "feasible": r["objective"].feasible}}
        for (c, label), r in rows.items()}
    data["_settings"] = {"objective": spec.as_dict(), "heldout_seed": held.seed, "heldout_size": held.size,
                         "n_trials": {c: metas[c]["n_complete"] for c in found}}
    write_text(out / "comparison.json", json.dumps(data, indent=2, default=float) + "\n")
    write_text(out / "comparison.md", table)
    plot_comparison(rows, found, spec, out / "comparison.png")
    summary = _summary(rows, found, spec, held, metas, table)
    write_text(out / "SUMMARY.md", summary)
    return data


def _fmt(x, f="{:.3e}"):
    return "inf" if not math.isfinite(x) else f.format(x)


def _comparison_table(rows, found, spec, held):
    lim = spec.limits
    head = ("| controller | gains | case 1 RMS [rad] | case 1 peak tau [N m] | case 1 TV [N m/s] | case 1 within limits "
            f"| held-out worst RMS [rad] | held-out median RMS [rad] | held-out max peak [N m] | held-out max TV [N m/s] "
            f"| held-out runs breaking limits/failing |\n|" + "---|" * 11 + "\n")
    lines = []
    for c in found:
        for label in ("paper", "tuned"):
            r = rows[(c, label)]
            e1, eh = r["case1"], r["heldout"]
            v = eh.violations(lim)
            nbad = int(np.sum((eh.status != "ok") | (eh.peak > lim.peak_torque) | (eh.tv > lim.chattering)))
            lines.append(f"| {c} | {label} | {_fmt(e1.worst_rms)} | {_fmt(float(e1.peak[0]), '{:.1f}')} | "
                         f"{_fmt(float(e1.tv[0]), '{:.1f}')} | {'yes' if e1.feasible else 'no'} | "
                         f"{_fmt(eh.worst_rms)} | {_fmt(eh.median_rms)} | {_fmt(float(np.max(eh.peak)), '{:.1f}')} | "
                         f"{_fmt(float(np.max(eh.tv)), '{:.1f}')} | {nbad}/{eh.size} "
                         f"(fail {v['failed']}, peak {v['peak_torque']}, TV {v['chattering']}) |")
    note = (f"\nRMS = sqrt(rms_1^2 + rms_2^2) of e = q - q_d. Case 1: Table 1 case 1, paper true plant, 30 s at 1 ms, "
            f"window [5, 30] s. Held-out: {held.size} runs drawn with seed {held.seed} (objective: "
            f"{spec.ensemble_size} runs, seed {spec.seed}), {spec.t_final:g} s at dt={spec.dt:g} s, window "
            f"[{spec.transient:g}, {spec.t_final:g}] s. Limits: peak |tau_i| <= {lim.peak_torque:g} N m, "
            f"TV(tau_i)/s <= {lim.chattering:g} N m/s.\n")
    return head + "\n".join(lines) + "\n" + note


def _summary(rows, found, spec, held, metas, table):
    lim = spec.limits
    L = ["# Gain tuning: summary", ""]
    L.append(f"Every controller was tuned by the same objective: worst-case RMS tracking error over a seeded "
             f"ensemble of {spec.ensemble_size} runs (seed {spec.seed}; Table 1 initial states +- {spec.q0_spread:g} rad, "
             f"true m1, m2, J1, J2 = nominal x U(1.2 +- {spec.param_spread:g}), disturbance (26), "
             f"{spec.t_final:g} s at {spec.dt:g} s, window [{spec.transient:g}, {spec.t_final:g}] s), under the same "
             f"limits: peak |tau_i| <= {lim.peak_torque:g} N m and torque total variation <= {lim.chattering:g} N m/s.")
    L.append("")
    L.append("Trials per study: " + ", ".join(f"{c} {metas[c]['n_complete']}" for c in found) + ".")
    L.append("")
    L.append("## Verdict")
    L.append("")

    def tuned(c, key):
        return rows[(c, "tuned")][key]

    if "ftnsm" in found and len(found) > 1:
        f_h = tuned("ftnsm", "heldout")
        f_1 = tuned("ftnsm", "case1")
        for c in found:
            if c == "ftnsm":
                continue
            o_h, o_1 = tuned(c, "heldout"), tuned(c, "case1")
            for what, a, b in (("held-out ensemble (worst-case RMS)", f_h, o_h), ("paper case 1 (RMS)", f_1, o_1)):
                if not a.feasible and b.feasible:
                    L.append(f"- On the {what}, tuned FTNSM breaks a limit while tuned {c.upper()} does not: "
                             f"FTNSM does **not** beat {c.upper()} ({a.worst_rms:.3e} vs {b.worst_rms:.3e} rad).")
                    continue
                if a.feasible and not b.feasible:
                    L.append(f"- On the {what}, tuned {c.upper()} breaks a limit while tuned FTNSM does not: "
                             f"FTNSM beats {c.upper()} ({a.worst_rms:.3e} vs {b.worst_rms:.3e} rad, "
                             f"{b.worst_rms / a.worst_rms:.3g}x lower error).")
                    continue
                ra, rb = a.worst_rms, b.worst_rms
                if 1.0 / ON_PAR < rb / ra < ON_PAR:
                    L.append(f"- On the {what}, tuned FTNSM and tuned {c.upper()} are **on par**: {ra:.3e} vs "
                             f"{rb:.3e} rad (ratio {rb / ra:.2f}, within {ON_PAR:g}x either way).")
                elif ra < rb:
                    L.append(f"- On the {what}, tuned FTNSM **beats** tuned {c.upper()}: {ra:.3e} vs {rb:.3e} rad, "
                             f"{rb / ra:.2f}x lower error.")
                else:
                    L.append(f"- On the {what}, tuned FTNSM does **not** beat tuned {c.upper()}: {ra:.3e} vs "
                             f"{rb:.3e} rad ({c.upper()} is {ra / rb:.2f}x lower).")
        L.append("")
    L.append("Tuning versus the paper's gains (held-out worst-case RMS):")
    L.append("")
    def nbad(e):
        return int(np.sum((e.status != "ok") | (e.peak > lim.peak_torque) | (e.tv > lim.chattering)))

    for c in found:
        p, t = rows[(c, "paper")]["heldout"], tuned(c, "heldout")
        ratio = p.worst_rms / t.worst_rms if math.isfinite(p.worst_rms) and t.worst_rms > 0 else float("nan")
        L.append(f"- {c}: paper {_fmt(p.worst_rms)} (runs breaking a limit: {nbad(p)}/{p.size}) -> tuned "
                 f"{_fmt(t.worst_rms)} ({nbad(t)}/{t.size}); error ratio paper/tuned {ratio:.3g}.")
    L.append("")
    L.append("## Table")
    L.append("")
    L.append(table)
    L.append("Figures: comparison.png, history_<controller>.png. Numbers: comparison.json.")
    return "\n".join(L) + "\n"


def plot_comparison(rows, found, spec, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(12, 8))
    colors = {"ctc": "C0", "ftnsm": "C3", "anftsmc": "C2"}
    ax = axes[0, 0]
    for c in found:
        for label, ls in (("paper", "--"), ("tuned", "-")):
            res = rows[(c, label)]["result"]
            en = np.linalg.norm(res.error, axis=1)
            ax.semilogy(res.t, np.maximum(en, 1e-9), ls, color=colors[c], lw=1, label=f"{c} {label}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||q - q_d|| [rad]")
    ax.set_title("paper case 1: tracking error")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, which="both", alpha=0.3)
    ax = axes[0, 1]
    for c in found:
        for label, ls in (("paper", "--"), ("tuned", "-")):
            res = rows[(c, label)]["result"]
            ax.plot(res.t, res.tau[:, 0], ls, color=colors[c], lw=0.8, label=f"{c} {label}")
    ax.set_xlim(0, 10)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tau_1 [N m]")
    ax.set_title("paper case 1: joint-1 torque (first 10 s)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(True, alpha=0.3)
    for ax, key, title in ((axes[1, 0], "case1", "paper case 1: RMS error [5, 30] s"),
                           (axes[1, 1], "heldout", "held-out ensemble: worst-case RMS error")):
        x = np.arange(len(found))
        for k, (label, off) in enumerate((("paper", -0.2), ("tuned", 0.2))):
            vals = [rows[(c, label)][key].worst_rms for c in found]
            feas = [rows[(c, label)][key].feasible for c in found]
            top = max([v for v in vals if math.isfinite(v)] + [1e-6]) * 3
            for i, (v, f) in enumerate(zip(vals, feas)):
                h = v if math.isfinite(v) else top
                ax.bar(x[i] + off, h, width=0.38, color=colors[found[i]], alpha=0.45 if label == "paper" else 0.95,
                       hatch=None if f else "xx", edgecolor="k")
                ax.text(x[i] + off, h, ("%.2e" % v if math.isfinite(v) else "diverged") + ("" if f else "\n(limit)"),
                        ha="center", va="bottom", fontsize=7)
        ax.set_yscale("log")
        ax.set_xticks(x, [f"{c}\npaper | tuned" for c in found])
        ax.set_ylabel("RMS error [rad]")
        ax.set_title(title + " (hatched: breaks a limit)")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.suptitle(f"paper vs tuned gains (limits: peak {spec.limits.peak_torque:g} N m, "
                 f"TV {spec.limits.chattering:g} N m/s)")
    fig.tight_layout()
    from ._io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
