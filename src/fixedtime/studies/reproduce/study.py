"""Running the reproduction: the paper's scenarios, their metrics and the bounds.

``run(settings)`` returns a :class:`ReproduceData`; nothing is written here
(see :mod:`.write`)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from ... import bounds as B
from ... import metrics as M
from ... import paper
from ..._report import vec
from ...controllers import FTNSMGains
from ...scenarios import load_scenario
from .claims import READINGS, TIMING_REPEATS, chatter_numbers, claims

SCENARIOS = ("section_4_1", "section_4_2", "printed_readings")

#: the joint reducer of the reproduction's metrics: every number is per joint
REDUCER = "joint"
#: the norm of z1 in the reduced-dynamics check of Theorem 1 (the 2-norm, as the theorem is stated)
CHECK_NORM = "2"


@dataclass(frozen=True)
class ReproduceSettings:
    """What :func:`run` reproduces. ``t_final``: horizon [s] (None: the paper's 30 s);
    ``timing_repeats``: interleaved runs per controller of the computation-time claim
    (the claim uses the medians of the per-repeat ratios)."""

    t_final: float | None = None
    timing_repeats: int = TIMING_REPEATS

    def __post_init__(self):
        t = paper.T_FINAL if self.t_final is None else self.t_final
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise TypeError(f"t_final must be a positive number of seconds or None, got {self.t_final!r}") from None
        if not (math.isfinite(t) and t > 0):
            raise ValueError(f"t_final must be a positive number of seconds, got {self.t_final!r}")
        object.__setattr__(self, "t_final", t)
        r = self.timing_repeats
        if isinstance(r, bool) or not isinstance(r, int) or r < 1:
            raise ValueError(f"timing_repeats must be a positive integer, got {r!r}")


@dataclass
class ReproduceData:
    """Outcome of :func:`run`: ``runs`` {id: {spec, scenario, scenario_title,
    result}} (the trajectories, for the figures) and ``metrics`` (the plain
    analysis data written to metrics.json, claims included)."""

    settings: ReproduceSettings
    runs: dict
    metrics: dict
    wall_time: float = float("nan")
    files: list = field(default_factory=list)


def _noop(msg):
    pass


def run(settings: ReproduceSettings | None = None, *, executor=None, progress=None) -> ReproduceData:
    """Simulate every run of the three scenarios, time the controllers and
    compute the metrics, bounds and claims. ``executor`` is accepted for the
    common study shape; these runs are few and short and run here, in order.
    ``progress``: called with one line of text per step."""
    settings = ReproduceSettings() if settings is None else settings
    if not isinstance(settings, ReproduceSettings):
        raise TypeError(f"settings must be ReproduceSettings, got {type(settings).__name__}")
    say = progress or _noop
    t0 = time.perf_counter()
    t_final = settings.t_final
    say("[1/4] simulating the three scenarios")
    runs = run_all(t_final, say)
    say(f"  timing: {settings.timing_repeats} interleaved repeats; chattering: the FTNSM and ANFTSMC runs at dt/2")
    timing = time_controllers(runs, t_final, settings.timing_repeats)
    chatter = chattering_runs(runs, t_final)
    say("[2/4] metrics, bounds and claims")
    data = analyse(runs, t_final, timing, say, repeats=settings.timing_repeats, chattering=chatter)
    return ReproduceData(settings=settings, runs=runs, metrics=data, wall_time=time.perf_counter() - t0)


# ---- running -----------------------------------------------------------------------------
def report_window(t_final):
    """(5, 30) s for the paper's horizon; scaled into shorter runs."""
    return (min(5.0, 0.5 * t_final), min(30.0, t_final))


def run_all(t_final=None, progress=_noop):
    """Run every run of the three scenarios; returns {id: dict(spec, scenario, result)}."""
    runs = {}
    for name in SCENARIOS:
        scen = load_scenario(name)
        for spec in scen.runs:
            t1 = time.perf_counter()
            res = spec.run(t_final)
            runs[spec.id] = {"spec": spec, "scenario": scen.name, "scenario_title": scen.title, "result": res}
            progress(f"  {scen.name}/{spec.id:<22s} {res.status:<9s} rms e = {_rms_text(res)} rad "
                     f"({time.perf_counter() - t1:.2f} s)")
    return runs


def _rms_text(res):
    try:
        return vec(M.rms_error(res, M.clip_window(res, report_window(res.t[-1]))))
    except (ValueError, TypeError):
        return "n/a"


TIMED = ("ctc", "anftsmc", "ftnsm", "ftnsm_printed")


def time_controllers(runs, t_final, repeats=TIMING_REPEATS):
    """Wall times [s] of the Section 4.1 runs and the printed FTNSM, ``repeats`` rounds,
    each round running every controller once in turn (so that the load of the machine
    is shared by all of them): {run id: [s per round]}."""
    walls = {rid: [] for rid in TIMED}
    for _ in range(repeats):
        for rid in TIMED:
            walls[rid].append(float(runs[rid]["spec"].run(t_final).wall_time))
    return walls


def chattering_runs(runs, t_final):
    """Claim 2's inputs: {reading: {"ftnsm": chatter_numbers, "anftsmc": ...}}, each run
    again at half the step, against the CTC run at the step."""
    window = report_window(t_final)
    base = runs["ctc"]["result"]
    half = {}
    out = {}
    for rd, r in READINGS.items():
        out[rd] = {}
        for key in ("ftnsm", "anftsmc"):
            rid = r[key]
            if rid not in half:
                spec = runs[rid]["spec"]
                half[rid] = replace(spec, sim={**spec.sim, "dt": spec.options.dt / 2}).run(t_final)
            out[rd][key] = chatter_numbers(runs[rid]["result"], half[rid], base, window[0], window)
    return out


# ---- analysis -----------------------------------------------------------------------------
def analyse(runs, t_final, timing, progress=_noop, repeats=TIMING_REPEATS, chattering=None):
    """Metrics of every run, the bounds, and the claims table (plain data). ``timing``:
    {run id: [wall s per interleaved round]}; ``chattering``: :func:`chattering_runs`
    (computed here when None)."""
    window = report_window(t_final)
    tols = M.DEFAULT_TOLERANCES
    mets = {}
    for rid, r in runs.items():
        mets[rid] = {"scenario": r["scenario"], "label": r["spec"].label, "spec": r["spec"].describe(),
                     "metrics": M.summarize(r["result"], window=window, tolerances=tols)}
    progress("  bounds: Theorem 1, Remark 2, reduced-dynamics check from 0.1 to 1e4 rad ...")
    g = FTNSMGains()
    per, overall = B.theorem1_bound(g, 2)
    check = B.theorem1_check(g, starts=np.logspace(-1, 4, 11), tol=1e-6,
                             directions=((1.0, 1.0), (1.0, 0.0), (0.0, 1.0)), norm=CHECK_NORM)
    est = B.settling_time_estimate(g, 2)
    bnds = {
        "theorem1": {"per_joint": per.tolist(), "overall": overall},
        "remark2": {"T_a": B.remark2_Ta(g), "T_a_per_joint": B.remark2_Ta(g, per_joint=True).tolist(),
                    "T_b_printed": B.remark2_Tb(g, variant="printed"),
                    "T_b_printed_per_joint": B.remark2_Tb(g, variant="printed", per_joint=True).tolist(),
                    "T_b_derived": B.remark2_Tb(g, variant="derived"),
                    "T_b_derived_per_joint": B.remark2_Tb(g, variant="derived", per_joint=True).tolist()},
        "theorem1_check": check,
        "theorem1_check_norm": CHECK_NORM,
        "settling_estimate": est,
        "lemma1_reconstruction": {"q1": est["q1"], "q2": est["q2"]},
    }
    data = {"t_final": t_final, "window": list(window), "tolerances": list(tols), "cutoff": M.DEFAULT_CUTOFF,
            "runs": mets, "bounds": bnds,
            "timing": {"walls": timing, "wall_time": {k: float(np.median(v)) for k, v in timing.items()},
                       "matlab": dict(paper.MATLAB_TIMES), "repeats": len(next(iter(timing.values())))},
            "chattering": chattering if chattering is not None else chattering_runs(runs, t_final)}
    data["claims"] = claims(data)
    return data


