"""Robustness sweeps on the paper's case 1 (issue 7).

Each sweep perturbs one factor of the paper's Section 4 setup (true plant
1.2 x nominal, disturbance (26), reference (27), Table 1 case 1) and runs the
four controller variants of :data:`VARIANTS` through
:func:`fixedtime.simulate_batch`:

===================  ==========================================================
factor               what changes
===================  ==========================================================
``torque_limit``     actuator saturation |tau_i| <= L on both joints, with
                     ``anti_windup="none"`` and ``"freeze"`` as two series
``noise_q``          Gaussian noise on the measured q (std per joint) [rad]
``noise_dq``         Gaussian noise on the measured dq (std per joint) [rad/s]
``quantization``     encoder resolution of the measured q [rad]
``control_period``   sampled-data control (zero-order hold) [s], without and
                     with a one-period delay as two series
``param_scale``      the true plant = nominal.scaled(...) with one factor for
                     the masses and inertias ("all"), masses only, inertias only
===================  ==========================================================

Every run gives one row (a dict) with its status and the metrics of
NOTES.md: RMS tracking error over the window (``rms``: norm over joints of the
per-joint RMS), peak |tau| (over the whole run, max over joints), chattering as
total variation of tau per second over the window (``tv``: sum over joints)
and the RMS of tau above 20 Hz over the window (``hf``: norm over joints).
:func:`summarize` turns the rows into the Markdown of ``ROBUSTNESS.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import paper
from ._validate import finite_float
from .batch import simulate_batch
from .controllers.factory import make_controller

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
#: Cut-off of the high-frequency torque RMS [Hz].
HF_CUTOFF = 20.0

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
        if isinstance(self.seeds, bool) or not isinstance(self.seeds, int) or self.seeds < 1:
            raise ValueError(f"seeds must be a positive integer, got {self.seeds!r}")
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
    "torque_limit": Factor("torque_limit", "torque limit L [N m] (both joints)", "N m", True, "down",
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


def _norm(a):
    a = np.asarray(a, dtype=float)
    return np.sqrt(np.sum(a * a, axis=-1))


def hf_rms(t, tau, window, cutoff=HF_CUTOFF):
    """RMS over ``window`` of the part of ``tau`` (S, n) above ``cutoff`` Hz
    (FFT of the windowed samples, bins below the cut-off zeroed), per joint."""
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if t.size < 2:
        return np.full(tau.shape[-1], np.nan)
    dt = t[1] - t[0]
    m = (t >= window[0] - 1e-9 * dt) & (t <= window[1] + 1e-9 * dt)
    x = tau[m]
    if x.shape[0] < 4 or not np.isfinite(x).all():
        return np.full(tau.shape[-1], np.nan)
    X = np.fft.rfft(x, axis=0)
    f = np.fft.rfftfreq(x.shape[0], dt)
    X[f < cutoff] = 0.0
    y = np.fft.irfft(X, n=x.shape[0], axis=0)
    return np.sqrt(np.mean(y * y, axis=0))


def _rows_from_batch(br, cfg, meta):
    rows = []
    for b in range(br.size):
        st = str(br.status[b])
        hf = hf_rms(br.t, br.tau[b], br.window) if st == "ok" else np.full(br.tau.shape[-1], np.nan)
        row = dict(meta[b])
        row.update(status=st, t_stop=float(br.t_stop[b]),
                   rms=float(_norm(br.rms_error[b])) if st == "ok" else math.inf,
                   rms_joints=[float(v) for v in br.rms_error[b]],
                   peak=float(np.max(br.peak_tau[b])), tv=float(np.sum(br.tv_tau[b])),
                   hf=float(_norm(hf)))
        rows.append(row)
    return rows


def _controller(variant, model):
    label, name, settings = variant
    return make_controller(name, model, settings)


def _batch(cfg, setup, variant, *, plants=None, seed=0, B=1, **opts):
    ctrl = _controller(variant, setup.model)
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


def run_sweeps(cfg: SweepConfig | None = None, progress=None) -> list:
    """Run the baseline and every factor of ``cfg`` for every variant; return rows."""
    cfg = SweepConfig() if cfg is None else cfg
    if not isinstance(cfg, SweepConfig):
        raise TypeError(f"cfg must be a SweepConfig, got {type(cfg).__name__}")
    say = progress or (lambda msg: None)
    setup = paper.paper_case(cfg.case)
    rows = []
    nv = len(VARIANTS)
    for i, var in enumerate(VARIANTS):
        br = _batch(cfg, setup, var)
        rows += _rows_from_batch(br, cfg, [dict(factor="baseline", series="", value=math.nan,
                                                variant=var[0], seed=0)])
    say(f"baseline: {nv} runs")
    for key in cfg.factors:
        fac = FACTORS[key]
        n0 = len(rows)
        if key == "param_scale":
            for var in VARIANTS:
                plants, meta = [], []
                for grp, names in PARAM_GROUPS.items():
                    for s in cfg.param_scales:
                        plants.append(setup.model.scaled(**{p: s for p in names}))
                        meta.append(dict(factor=key, series=grp, value=float(s), variant=var[0], seed=0))
                rows += _rows_from_batch(_batch(cfg, setup, var, plants=plants), cfg, meta)
                say(f"{key}: {var[0]} done ({len(plants)} runs)")
        else:
            grid = _grid(cfg, key)
            noisy = key in ("noise_q", "noise_dq")
            B = cfg.seeds if noisy else 1
            for j, (series, value, opts) in enumerate(grid):
                for var in VARIANTS:
                    if series == "anti_windup=freeze" and var[1] == "ctc":
                        continue  # CTC has no state: freeze changes nothing
                    br = _batch(cfg, setup, var, B=B, seed=0, **opts)
                    rows += _rows_from_batch(br, cfg, [dict(factor=key, series=series, value=float(value),
                                                            variant=var[0], seed=b) for b in range(B)])
                say(f"{key}: {j + 1}/{len(grid)} ({series + ', ' if series else ''}{value:g} {fac.unit})")
        say(f"{key}: {len(rows) - n0} runs")
    return rows


# ---------------------------------------------------------------------------
# aggregation and summary
# ---------------------------------------------------------------------------

def aggregate(rows, factor, series, variant):
    """(values, rms, peak, tv, hf, n_failed_status) for one curve: the median
    over seeds of each metric (rms = inf if any seed failed)."""
    sel = [r for r in rows if r["factor"] == factor and r["series"] == series and r["variant"] == variant]
    vals = sorted({r["value"] for r in sel})
    out = {k: [] for k in ("rms", "peak", "tv", "hf", "bad")}
    for v in vals:
        rs = [r for r in sel if r["value"] == v]
        bad = sum(r["status"] != "ok" for r in rs)
        out["bad"].append(bad)
        out["rms"].append(math.inf if bad else float(np.median([r["rms"] for r in rs])))
        for k in ("peak", "tv", "hf"):
            xs = [r[k] for r in rs if np.isfinite(r[k])]
            out[k].append(float(np.median(xs)) if xs else math.nan)
    return np.array(vals), {k: np.array(v, dtype=float) for k, v in out.items()}


def baseline(rows, variant):
    for r in rows:
        if r["factor"] == "baseline" and r["variant"] == variant:
            return r
    raise ValueError(f"no baseline row for {variant!r}")


def _ordered(vals, harder):
    """Indices of ``vals`` from mildest to harshest."""
    idx = list(range(len(vals)))
    return idx[::-1] if harder == "down" else idx


def thresholds(rows, factor, series, variant):
    """(first degraded value, first failed value, reason) walking from the
    mildest to the harshest level; None where it never happens."""
    fac = FACTORS[factor]
    vals, m = aggregate(rows, factor, series, variant)
    base = baseline(rows, variant)["rms"]
    deg = fail = None
    why = ""
    for i in _ordered(vals, fac.harder):
        r = m["rms"][i]
        if deg is None and (m["bad"][i] or r > DEGRADE_FACTOR * base):
            deg = vals[i]
        if fail is None and (m["bad"][i] or r > RMS_FAIL):
            fail = vals[i]
            why = "status " + _bad_status(rows, factor, series, variant, vals[i]) if m["bad"][i] \
                else f"RMS {r:.3g} rad"
    return deg, fail, why


def _bad_status(rows, factor, series, variant, value):
    sts = sorted({r["status"] for r in rows if r["factor"] == factor and r["series"] == series
                  and r["variant"] == variant and r["value"] == value and r["status"] != "ok"})
    return "/".join(sts)


def tolerated_range(rows, factor, series, variant, limit):
    """For a two-sided factor: the (lowest, highest) value of the contiguous
    stretch around 1 where rms <= limit(variant baseline) and the run is ok."""
    vals, m = aggregate(rows, factor, series, variant)
    base = baseline(rows, variant)["rms"]
    good = [(not m["bad"][i]) and m["rms"][i] <= limit(base) for i in range(len(vals))]
    if 1.0 not in list(vals):
        return None
    c = list(vals).index(1.0)
    if not good[c]:
        return None
    lo = hi = c
    while lo > 0 and good[lo - 1]:
        lo -= 1
    while hi < len(vals) - 1 and good[hi + 1]:
        hi += 1
    return vals[lo], vals[hi]


def _fmt(v):
    if v is None:
        return "—"
    if isinstance(v, str):
        return v
    if not np.isfinite(v):
        return "fail"
    return f"{v:.3g}"


def summarize(rows, cfg: SweepConfig, wall_time: float | None = None, command: str = "fixedtime robustness") -> str:
    """Markdown summary (ROBUSTNESS.md) computed from ``rows``."""
    variants = [v[0] for v in VARIANTS]
    L = []
    L.append("# Robustness of CTC, ANFTSMC and FTNSM on the paper's case 1\n")
    L.append(f"Produced by `{command}`"
             + (f" in {wall_time:.0f} s" if wall_time is not None else "") + ". "
             f"Setup: paper Section 4 (true plant 1.2 x nominal, disturbance (26), reference (27)), "
             f"Table 1 case {cfg.case}, RK4 dt = {cfg.dt:g} s, horizon {cfg.t_final:g} s; metrics over "
             f"t in [{cfg.window[0]:g}, {cfg.window[1]:g}] s. Noise levels use {cfg.seeds} seeds "
             f"(medians shown).\n")
    L.append("Metrics: **RMS** = norm over the joints of the per-joint RMS tracking error [rad]; "
             "**peak** = max |tau_i| over the run [N m]; **TV** = total variation of tau per second "
             "over the window, summed over joints [N m/s]; **HF** = RMS of tau above "
             f"{HF_CUTOFF:g} Hz over the window, norm over joints [N m].\n")
    L.append(f"A variant is **degraded** at a level where its RMS exceeds {DEGRADE_FACTOR:g} x its own "
             f"baseline RMS, and **fails** where a run ends with status diverged/non-finite or its RMS "
             f"exceeds {RMS_FAIL:g} rad. Levels are walked from the mildest to the harshest.\n")
    L.append("## Baseline (paper setup, no perturbation)\n")
    L.append("| variant | status | RMS [rad] | peak [N m] | TV [N m/s] | HF [N m] |")
    L.append("|---|---|---|---|---|---|")
    for v in variants:
        b = baseline(rows, v)
        L.append(f"| {v} | {b['status']} | {b['rms']:.3g} | {b['peak']:.3g} | {b['tv']:.3g} | {b['hf']:.3g} |")
    L.append("")
    for key in cfg.factors:
        fac = FACTORS[key]
        L.append(f"## {key}: {fac.label}\n")
        if fac.note:
            L.append(fac.note + ".\n")
        for series in fac.series:
            present = [r for r in rows if r["factor"] == key and r["series"] == series]
            if not present:
                continue
            if series:
                L.append(f"### {series}\n")
            vals = sorted({r["value"] for r in present})
            L.append("| variant | " + " | ".join(f"{v:g}" for v in vals) + " |")
            L.append("|---|" + "---|" * len(vals))
            for v in variants:
                x, m = aggregate(rows, key, series, v)
                if x.size == 0:
                    continue
                L.append(f"| {v} RMS | " + " | ".join(_fmt(r) for r in m["rms"]) + " |")
            for v in variants:
                x, m = aggregate(rows, key, series, v)
                if x.size == 0:
                    continue
                L.append(f"| {v} peak/TV | " + " | ".join(f"{p:.3g}/{t:.3g}" for p, t in zip(m["peak"], m["tv"]))
                         + " |")
            L.append("")
            L.extend(_verdict(rows, key, series, variants))
            L.append("")
    return "\n".join(L) + "\n"


def _verdict(rows, key, series, variants):
    fac = FACTORS[key]
    out = []
    if fac.harder == "both":
        for v in variants:
            if not any(r["factor"] == key and r["series"] == series and r["variant"] == v for r in rows):
                continue
            within = tolerated_range(rows, key, series, v, lambda b: DEGRADE_FACTOR * b)
            alive = tolerated_range(rows, key, series, v, lambda b: RMS_FAIL)
            out.append(f"- {v}: within {DEGRADE_FACTOR:g} x baseline RMS for scale in "
                       f"{_range(within)}; not failed for scale in {_range(alive)}.")
        return out
    res = {}
    for v in variants:
        if not any(r["factor"] == key and r["series"] == series and r["variant"] == v for r in rows):
            continue
        res[v] = thresholds(rows, key, series, v)
    for v, (deg, fail, why) in res.items():
        d = "never degraded" if deg is None else f"degraded from {deg:g} {fac.unit}"
        f = "never fails" if fail is None else f"fails from {fail:g} {fac.unit} ({why})"
        out.append(f"- {v}: {d}; {f}.")
    first = _first(res, fac.harder)
    if first and len(first.split(", ")) == len(res) > 1:
        out.append("- Degrades first: no difference, every variant degrades at the same level.")
    elif first:
        out.append(f"- Degrades first: **{first}**.")
    return out


def _range(r):
    return "none of the levels" if r is None else f"[{r[0]:g}, {r[1]:g}]"


def _first(res, harder):
    """The variant whose degradation starts at the mildest level (ties: all named)."""
    key = (lambda v: -v) if harder == "down" else (lambda v: v)
    scored = [(key(d), v) for v, (d, f, w) in res.items() if d is not None]
    if not scored:
        return ""
    best = min(s for s, _ in scored)
    return ", ".join(v for s, v in scored if s == best)
