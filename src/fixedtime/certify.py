"""Certify the fixed-time claim at scale: settling time against initial error.

``certify()`` samples initial tracking errors log-uniformly in magnitude (positions
[rad] and velocities [rad/s], independent magnitudes, uniformly random directions)
and measures, for each sample,

* the **closed loop** (the paper's true plant, nominal model, disturbance (26),
  reference (27), started at q0 = q_d(0) + e0, dq0 = dq_d(0) + de0) under the
  adaptive FTNSM with each sliding variable of Remark 2 (``surface`` = ``ftnsm``,
  ``huang_jia``, ``ni``, same gains) and under CTC and ANFTSMC as references:
  run with :func:`fixedtime.simulate_batch` in metrics mode; per run the status,
  the time after which max_i |e_i| stays within each tolerance until the end of
  the horizon, and the time after which ||sigma|| stays within its residual band;
* the **reduced sliding dynamics** of Theorem 1, dz1/dt = -chi(z1) (a1 sig^Theta(z1)
  + a2 sig^(T3/T4)(z1)), from the same position errors e0, for each surface: the
  time at which max_i |z1_i| first drops to each tolerance and the time at which
  z1 reaches 0 exactly (this dynamics is monotone, so "enter" is "enter and stay").

Work is split into chunks written to ``DIR/chunks/`` as they finish (atomically),
so an interrupted run resumes from its partial results, and the chunks run on
any ``concurrent.futures.Executor``. The outcome is ``DIR/certificate.npz`` (every
per-run number), figures, and ``DIR/CERTIFICATE.md`` whose verdicts are computed
from the data.

Error measure: the **max over joints** (infinity norm) of |e_i| (closed loop) and
of |z1_i| (reduced dynamics). The x-axis "initial error magnitude" of the
closed-loop figures is the 2-norm of the stacked vector (e0 [rad], de0 [rad/s]);
for the reduced dynamics it is ||e0||.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from numba import njit

from ._io import atomic_path, ensure_writable_dir, write_text

__all__ = ["certify", "CertifySettings", "Certificate", "sample_initial_errors", "reduced_times",
           "CLOSED_LOOP_CONFIGS", "SURFACES"]

SURFACES = ("ftnsm", "huang_jia", "ni")

#: closed-loop configurations: name -> (controller, settings for make_controller)
CLOSED_LOOP_CONFIGS = {
    "ftnsm": ("ftnsm", {"surface": "ftnsm"}),
    "huang_jia": ("ftnsm", {"surface": "huang_jia"}),
    "ni": ("ftnsm", {"surface": "ni"}),
    "ctc": ("ctc", {}),
    "anftsmc": ("anftsmc", {}),
}

STATUS_CODES = {"ok": 0, "diverged": 1, "non-finite": 2}
STATUS_NAMES = ("ok", "diverged", "non-finite")


# ---------------------------------------------------------------------------------------
# settings and sampling
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CertifySettings:
    """Everything that determines a certificate (its fingerprint guards ``resume``).

    samples            number of sampled initial errors (reduced dynamics runs all)
    closed_loop_samples  how many of them (the first ones) each closed-loop
                       configuration runs (None: all ``samples``)
    seed               seed of the sampler (numpy default_rng)
    low, high          range of the log-uniform magnitudes of e0 [rad] and de0 [rad/s]
    t_final, dt        closed-loop horizon and RK4 step [s]
    tolerances         error tolerances [rad]
    sigma_band         residual band of ||sigma||; None: calibrated per configuration
                       as 1.5 x max ||sigma|| over the second half of a run from the
                       paper's Table 1 case 1 initial state
    bound              |q|, |dq| above which a run counts as diverged
    configs            closed-loop configurations (keys of CLOSED_LOOP_CONFIGS)
    theta_switch       Theta switching of the ftnsm surface ("norm" as printed, or "element")
    chunk_size         closed-loop runs per chunk; reduced_chunk_size likewise
    dt_check_runs      diverged runs per configuration re-run at dt/10 (0: none)
    """

    samples: int = 10_000
    closed_loop_samples: int | None = 2_000
    seed: int = 0
    low: float = 1e-3
    high: float = 1e2
    t_final: float = 25.0
    dt: float = 1e-3
    tolerances: tuple = (0.1, 0.01, 0.001)
    sigma_band: float | None = None
    bound: float = 1e4
    configs: tuple = tuple(CLOSED_LOOP_CONFIGS)
    theta_switch: str = "norm"
    chunk_size: int = 250
    reduced_chunk_size: int = 2_500
    dt_check_runs: int = 40

    def __post_init__(self):
        def _int(name, v, minimum):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < minimum:
                raise ValueError(f"{name} must be an integer >= {minimum}, got {v!r}")
            object.__setattr__(self, name, int(v))

        _int("samples", self.samples, 1)
        _int("seed", self.seed, 0)
        _int("chunk_size", self.chunk_size, 1)
        _int("reduced_chunk_size", self.reduced_chunk_size, 1)
        _int("dt_check_runs", self.dt_check_runs, 0)
        if self.closed_loop_samples is None:
            object.__setattr__(self, "closed_loop_samples", self.samples)
        _int("closed_loop_samples", self.closed_loop_samples, 0)
        if self.closed_loop_samples > self.samples:
            raise ValueError(f"closed_loop_samples ({self.closed_loop_samples}) must not exceed samples "
                             f"({self.samples})")
        for name in ("low", "high", "t_final", "dt", "bound"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                    or not math.isfinite(v) or not v > 0:
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
            object.__setattr__(self, name, float(v))
        if not self.low < self.high:
            raise ValueError(f"low must be smaller than high, got low={self.low}, high={self.high}")
        if not self.dt < self.t_final:
            raise ValueError(f"dt ({self.dt}) must be smaller than t_final ({self.t_final})")
        tols = tuple(float(x) for x in np.atleast_1d(np.asarray(self.tolerances, dtype=float)))
        if not tols or not all(math.isfinite(x) and x > 0 for x in tols):
            raise ValueError(f"tolerances must be positive finite numbers, got {self.tolerances!r}")
        object.__setattr__(self, "tolerances", tols)
        if self.sigma_band is not None:
            v = self.sigma_band
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not v > 0:
                raise ValueError(f"sigma_band must be a positive number or None, got {v!r}")
            object.__setattr__(self, "sigma_band", float(v))
        configs = (self.configs,) if isinstance(self.configs, str) else tuple(self.configs)
        bad = [c for c in configs if c not in CLOSED_LOOP_CONFIGS]
        if bad or len(set(configs)) != len(configs):
            raise ValueError(f"configs must be distinct names from {list(CLOSED_LOOP_CONFIGS)}, got {configs!r}")
        object.__setattr__(self, "configs", configs)
        if self.theta_switch not in ("norm", "element"):
            raise ValueError(f"theta_switch must be 'norm' or 'element', got {self.theta_switch!r}")

    def fingerprint(self) -> str:
        return hashlib.sha256(json.dumps(asdict(self), sort_keys=True).encode()).hexdigest()[:16]


def sample_initial_errors(samples, seed=0, low=1e-3, high=1e2, n=2):
    """(e0, de0), each (samples, n): magnitudes log-uniform in [low, high]
    (position [rad] and velocity [rad/s] magnitudes drawn independently),
    directions uniform on the unit sphere of R^n. Deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    mags = 10.0 ** rng.uniform(math.log10(low), math.log10(high), size=(samples, 2))
    dirs = rng.standard_normal(size=(samples, 2, n))
    dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
    return mags[:, :1] * dirs[:, 0], mags[:, 1:] * dirs[:, 1]


# ---------------------------------------------------------------------------------------
# reduced sliding dynamics of Theorem 1, in the variable P = |z|^(1 - r)
# ---------------------------------------------------------------------------------------
# With P_i = |z1_i|^(1-r) (Appendix A), d P_i/dt = -(1-r) chi (a1_i |z1_i|^(Theta_i - r) + a2_i):
# finite and nonzero at z1_i = 0, so each component crosses 0 transversally at a finite time
# and the singular |z|^r of the original variable disappears. Extending the right-hand side
# to P_i < 0 with |z1_i| = max(P_i, 0)^(1/(1-r)) keeps it continuous, and a component that has
# crossed 0 contributes z1_i = 0 to chi and Theta exactly as the true (stopped) one does.
@njit(cache=True)
def _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, out):
    inv = 1.0 / (1.0 - r)
    s = 0.0
    for i in range(n):
        p = P[i]
        z = p ** inv if p > 0.0 else 0.0
        absz[i] = z
        s += z * z
    nrm = math.sqrt(s)
    chi = 1.0 + 2.0 * La * math.atan(Lb * nrm ** Lc) / math.pi if use_chi else 1.0
    if nrm > 1.0:
        th_norm = hi
    elif nrm < 1.0:
        th_norm = 1.0
    else:
        th_norm = 0.5 + 0.5 * hi
    for i in range(n):
        z = absz[i]
        if theta_mode == 0:
            th = th_norm
        elif theta_mode == 1:
            th = hi if z > 1.0 else (1.0 if z < 1.0 else 0.5 + 0.5 * hi)
        else:
            th = hi
        pw = z ** (th - r) if z > 0.0 else 0.0
        out[i] = -(1.0 - r) * chi * (a1[i] * pw + a2[i])


_DP_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_DP_A = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_DP_B5 = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_DP_B4 = np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])


@njit(cache=True)
def _dp_step(P, h, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, K, Y, absz, out, err):
    """One Dormand-Prince 5(4) step of length h from P (K[0] = f(P) given):
    5th-order result into ``out``, error estimate into ``err``; K[6] = f(out)."""
    for st in range(1, 7):
        for i in range(n):
            acc = P[i]
            for j in range(st):
                acc += h * _DP_A[st, j] * K[j, i]
            Y[i] = acc
        _reduced_rhs(Y, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[st])
    for i in range(n):
        y5 = P[i]
        e = 0.0
        for j in range(7):
            y5 += h * _DP_B5[j] * K[j, i]
            e += h * (_DP_B5[j] - _DP_B4[j]) * K[j, i]
        out[i] = y5
        err[i] = e


@njit(cache=True)
def _reduced_batch(Z0, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, levels, t_max, rtol, atol, T):
    """For each row of Z0 the first time at which max_i |z1_i| <= level_m^(1/(1-r))
    (``levels`` are in P units, ascending order not required; 0 means z1 = 0)."""
    B, n = Z0.shape
    L = levels.shape[0]
    P = np.empty(n)
    Pn = np.empty(n)
    Pm = np.empty(n)
    err = np.empty(n)
    K = np.empty((7, n))
    Km = np.empty((7, n))
    Y = np.empty(n)
    absz = np.empty(n)
    for b in range(B):
        pmax = 0.0
        for i in range(n):
            P[i] = abs(Z0[b, i]) ** (1.0 - r)
            pmax = max(pmax, P[i])
        remaining = 0
        for m in range(L):
            if pmax <= levels[m]:
                T[b, m] = 0.0
            else:
                T[b, m] = math.inf
                remaining += 1
        if remaining == 0:
            continue
        _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[0])
        fmax = 0.0
        for i in range(n):
            fmax = max(fmax, abs(K[0, i]))
        h = min(0.1, max(1e-8, 0.01 * pmax / max(fmax, 1e-300)))
        t = 0.0
        steps = 0
        while remaining > 0 and t < t_max and steps < 1_000_000:
            steps += 1
            h = min(h, t_max - t)
            _dp_step(P, h, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, K, Y, absz, Pn, err)
            en = 0.0
            cnt = 0
            for i in range(n):
                if P[i] > 0.0:
                    sc = atol + rtol * max(abs(P[i]), abs(Pn[i]))
                    en += (err[i] / sc) ** 2
                    cnt += 1
            en = math.sqrt(en / max(cnt, 1))
            if en > 1.0:
                h *= max(0.2, 0.9 * en ** -0.2)
                continue
            pn = -math.inf
            for i in range(n):
                pn = max(pn, Pn[i])
            for m in range(L):
                if math.isinf(T[b, m]) and pn <= levels[m]:
                    # bisection on the step length from the accepted state P
                    lo = 0.0
                    up = h
                    for _ in range(60):
                        mid = 0.5 * (lo + up)
                        for j in range(7):
                            for i in range(n):
                                Km[j, i] = K[j, i]
                        _dp_step(P, mid, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, Km, Y, absz,
                                 Pm, err)
                        pm = -math.inf
                        for i in range(n):
                            pm = max(pm, Pm[i])
                        if pm <= levels[m]:
                            up = mid
                        else:
                            lo = mid
                        if up - lo <= 1e-14 * max(1.0, t):
                            break
                    T[b, m] = t + up
                    remaining -= 1
            t += h
            for i in range(n):
                P[i] = Pn[i] if Pn[i] > 0.0 else 0.0
            _reduced_rhs(P, n, a1, a2, hi, r, La, Lb, Lc, use_chi, theta_mode, absz, K[0])
            h *= min(5.0, 0.9 * en ** -0.2) if en > 0.0 else 5.0


def reduced_times(z0, gains=None, tolerances=(0.1, 0.01, 0.001), surface="ftnsm", theta_switch="norm",
                  t_max=1e3, rtol=1e-10, atol=1e-12):
    """Times [s] at which the reduced sliding dynamics of Theorem 1 from each
    row of ``z0`` (B, n) first satisfy max_i |z1_i| <= tol, for each tolerance,
    and reach z1 = 0: returns (T (B, K), T0 (B,)); inf if not before ``t_max``.

    Integrated in P_i = |z1_i|^(1 - Theta3/Theta4) (Appendix A) with an adaptive
    Dormand-Prince 5(4) step; the crossings are located by bisection on the
    step length."""
    from .controllers.ftnsm import FTNSMGains

    g = FTNSMGains() if gains is None else gains
    if not isinstance(g, FTNSMGains):
        raise TypeError(f"gains must be FTNSMGains, got {type(g).__name__}")
    Z0 = np.ascontiguousarray(np.atleast_2d(np.asarray(z0, dtype=np.float64)))
    if Z0.ndim != 2 or not np.isfinite(Z0).all():
        raise ValueError(f"z0 must be a finite (B, n) array, got shape {np.shape(z0)}")
    if surface not in SURFACES:
        raise ValueError(f"surface must be one of {SURFACES}, got {surface!r}")
    if theta_switch not in ("norm", "element"):
        raise ValueError(f"theta_switch must be 'norm' or 'element', got {theta_switch!r}")
    tols = np.atleast_1d(np.asarray(tolerances, dtype=np.float64))
    if not (np.isfinite(tols).all() and (tols > 0).all()):
        raise ValueError(f"tolerances must be positive finite numbers, got {tolerances!r}")
    n = Z0.shape[1]
    r = g.Theta3 / g.Theta4
    hi = g.Theta1 / g.Theta2
    a1 = np.ascontiguousarray(g.per_joint("a1", n))
    a2 = np.ascontiguousarray(g.per_joint("a2", n))
    use_chi = surface == "ftnsm"
    theta_mode = {"huang_jia": 2, "ni": 1}.get(surface, 0 if theta_switch == "norm" else 1)
    levels = np.append(tols ** (1.0 - r), 0.0)
    T = np.empty((Z0.shape[0], levels.size))
    _reduced_batch(Z0, a1, a2, hi, r, g.Lambda_a, g.Lambda_b, g.Lambda_c, use_chi, theta_mode, levels,
                   float(t_max), float(rtol), float(atol), T)
    return T[:, :-1].copy(), T[:, -1].copy()


# ---------------------------------------------------------------------------------------
# bounds (from fixedtime.bounds)
# ---------------------------------------------------------------------------------------
def bound_lines(n=2):
    """{label: seconds} of the paper's bounds with the Section 4 gains."""
    from . import bounds
    from .controllers.ftnsm import FTNSMGains

    g = FTNSMGains()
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


#: the bound the closed-loop verdicts test (the paper's Section 4 claim, T ~ 21 s)
CLOSED_LOOP_BOUND = "paper's T = T_bar+T_sigma claim"


#: which bound each surface's reduced dynamics is claimed to respect
SURFACE_BOUND = {"ftnsm": "Theorem 1 (15)", "huang_jia": "Remark 2 T_a", "ni": "Remark 2 T_b derived"}


# ---------------------------------------------------------------------------------------
# chunks
# ---------------------------------------------------------------------------------------
def _paper_setup():
    from . import paper

    return paper.paper_case(1)


def _controller(config, model, theta_switch):
    from .controllers.factory import make_controller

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
    from .batch import simulate_batch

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
    from .simulate import simulate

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
    try:
        with np.load(path, allow_pickle=False) as f:
            if json.loads(str(f["__meta__"])) != meta:
                return None
            return {k: f[k] for k in f.files if k != "__meta__"}
    except (OSError, ValueError, KeyError):
        return None


@dataclass
class Certificate:
    """Outcome of :func:`certify`: ``data`` holds every per-run array, ``summary``
    the numbers of CERTIFICATE.md, ``files`` what was written."""

    settings: CertifySettings
    data: dict
    summary: dict
    bounds: dict
    files: list = field(default_factory=list)
    computed_chunks: int = 0
    reused_chunks: int = 0


def certify(out=None, *, settings=None, executor=None, resume=False, progress=None, threads=None,
            figures=True, **kwargs) -> Certificate:
    """Run the certification and (with ``out``) write chunks, ``certificate.npz``,
    figures and ``CERTIFICATE.md`` into the folder ``out``.

    ``settings``: a :class:`CertifySettings`, or give its fields as keywords
    (``samples=``, ``seed=``, ``t_final=``, ...). ``executor``: any
    ``concurrent.futures.Executor`` for the chunks (None: run them here, in
    order). ``resume``: reuse chunks already in ``out/chunks`` that belong to
    the same settings (else every chunk is recomputed). ``progress``: called as
    ``progress(done, total, label, seconds)`` after each chunk. ``threads``:
    Numba threads each chunk uses (None: leave as is; a process pool of w
    workers on c cores wants c // w).
    """
    if settings is None:
        settings = CertifySettings(**kwargs)
    elif kwargs:
        raise TypeError(f"give either settings or keyword fields, not both (got {sorted(kwargs)})")
    if not isinstance(settings, CertifySettings):
        raise TypeError(f"settings must be CertifySettings, got {type(settings).__name__}")
    if resume and out is None:
        raise ValueError("resume needs an output folder (out=...)")
    folder = chunk_dir = None
    if out is not None:
        folder = ensure_writable_dir(out)
        chunk_dir = ensure_writable_dir(folder / "chunks")
    s = settings
    fp = s.fingerprint()
    e0, de0 = sample_initial_errors(s.samples, s.seed, s.low, s.high)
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
    results = {}
    counters = {"computed": 0, "reused": 0, "done": 0}
    t0 = time.perf_counter()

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
                    continue
            full = dict(sp, settings=sdict, threads=threads, e0=e0[sp["a"]:sp["b"]], de0=de0[sp["a"]:sp["b"]])
            pending.append((k, sp, full))
        if counters["reused"] and progress:
            progress(counters["done"], total, f"reused {counters['reused']} chunks from {chunk_dir}",
                     time.perf_counter() - t0)

        def finish(k, sp, arrays):
            if chunk_dir is not None:
                _save_chunk(chunk_dir / f"{k}.npz", arrays, meta(sp))
            results[k] = arrays
            counters["computed"] += 1
            counters["done"] += 1
            if progress:
                progress(counters["done"], total, f"{sp['kind']} {sp['name']} runs {sp['a']}-{sp['b'] - 1}",
                         time.perf_counter() - t0)

        if executor is None:
            for k, sp, full in pending:
                finish(k, sp, _run_chunk(full))
        else:
            futs = {executor.submit(_run_chunk, full): (k, sp) for k, sp, full in pending}
            for f in as_completed(futs):
                k, sp = futs[f]
                finish(k, sp, f.result())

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
        data[f"{c}/sigma_band"] = np.array(bands[c])
    for surf in SURFACES:
        parts = [results[key(sp)] for sp in specs if sp["kind"] == "reduced" and sp["name"] == surf]
        data[f"reduced_{surf}/time"] = np.concatenate([p["time"] for p in parts])
        data[f"reduced_{surf}/time_zero"] = np.concatenate([p["time_zero"] for p in parts])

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
            elif got is not None:
                counters["reused"] += 1
            counters["done"] += 1
            if progress:
                progress(counters["done"], total, f"dt/10 re-run of {idx.size} failed {c} runs",
                         time.perf_counter() - t0)
            data[f"{c}/dtcheck_index"] = idx
            data[f"{c}/dtcheck_status"] = (got["status"] if got is not None else np.zeros(0, np.int8))
            data[f"{c}/dtcheck_max_error"] = (got["max_error"] if got is not None else np.zeros(0))
            chk.append(c)

    bl = bound_lines()
    extremes = _extreme_starts(s)
    summary = summarize(data, s, bl, bands, extremes)
    cert = Certificate(settings=s, data=data, summary=summary, bounds=bl,
                       computed_chunks=counters["computed"], reused_chunks=counters["reused"])
    if folder is not None:
        with atomic_path(folder / "certificate.npz", suffix=".npz") as tmp:
            np.savez_compressed(tmp, settings=np.array(json.dumps(sdict)), **{k.replace("/", "__"): v
                                                                             for k, v in data.items()})
        cert.files.append(folder / "certificate.npz")
        if figures:
            cert.files.extend(make_figures(cert, folder))
        write_text(folder / "CERTIFICATE.md", render_markdown(cert))
        cert.files.append(folder / "CERTIFICATE.md")
    return cert


def _extreme_starts(s):
    """Reduced dynamics from very large starts along (1, 1)/sqrt(2): does the time saturate?"""
    mags = np.array([1e2, 1e4, 1e6, 1e8])
    z0 = mags[:, None] * np.array([1.0, 1.0]) / math.sqrt(2.0)
    out = {}
    for surf in SURFACES:
        _, T0 = reduced_times(z0, tolerances=s.tolerances, surface=surf, theta_switch=s.theta_switch)
        out[surf] = dict(zip(mags.tolist(), T0.tolist()))
    return out


# ---------------------------------------------------------------------------------------
# analysis (pure functions of the data) and the markdown
# ---------------------------------------------------------------------------------------
def initial_magnitude(e0, de0):
    """2-norm of the stacked (e0 [rad], de0 [rad/s]) per run."""
    return np.sqrt((e0 ** 2).sum(axis=1) + (de0 ** 2).sum(axis=1))


def _spearman(x, y):
    """Spearman rank correlation (ties get average ranks); nan if undefined."""
    if x.size < 3:
        return float("nan")

    def ranks(v):
        order = np.argsort(v, kind="mergesort")
        r = np.empty(v.size)
        r[order] = np.arange(v.size, dtype=float)
        # average the ranks of ties
        vs = v[order]
        i = 0
        while i < v.size:
            j = i
            while j + 1 < v.size and vs[j + 1] == vs[i]:
                j += 1
            if j > i:
                r[order[i:j + 1]] = 0.5 * (i + j)
            i = j + 1
        return r

    rx, ry = ranks(x), ranks(y)
    if rx.std() == 0 or ry.std() == 0:
        return float("nan")
    return float(np.corrcoef(rx, ry)[0, 1])


def _decade_table(mag, times, low, high):
    """Per decade of ``mag``: runs, fraction settled, median and max settling time."""
    rows = []
    for d in range(int(math.floor(math.log10(low))), int(math.ceil(math.log10(high * math.sqrt(2.0) ** 2)))):
        m = (mag >= 10.0 ** d) & (mag < 10.0 ** (d + 1))
        if not m.any():
            continue
        t = times[m]
        fin = np.isfinite(t)
        rows.append({"decade": d, "runs": int(m.sum()), "settled": float(fin.mean()),
                     "median": float(np.median(t[fin])) if fin.any() else math.inf,
                     "max": float(t[fin].max()) if fin.any() else math.inf})
    return rows


def _verdict(mag, times, horizon, bound_value, bound_name, low, high):
    """A plain-language verdict on 'settling time independent of the initial state',
    computed from (magnitude, settling time) pairs; inf = did not settle.

    Fixed-time stability allows the settling time to grow with the initial error
    as long as it stays below one bound: the test is (1) every run settles,
    (2) no settled run exceeds the claimed bound, (3) the largest settling time
    has stopped growing over the top decades of initial error (saturation:
    max of the largest decade / max of the one below < 1.15, over decades that
    hold at least 5% of the runs)."""
    fin = np.isfinite(times)
    n = times.size
    if n == 0:
        return {"code": "no-data", "text": "no runs"}
    frac = float(fin.mean())
    rho = _spearman(np.log10(mag[fin]), times[fin]) if fin.sum() > 2 else float("nan")
    dec = _decade_table(mag, times, low, high)
    tmax = float(times[fin].max()) if fin.any() else math.inf
    full = [r for r in dec if r["runs"] >= max(5, 0.05 * n) and math.isfinite(r["max"])]
    top = (full[-1]["max"] / full[-2]["max"]) if len(full) >= 2 and full[-2]["max"] > 0 else math.nan
    exceed = int((times[fin] > bound_value).sum()) if bound_value is not None else 0
    info = {"settled_fraction": frac, "spearman_log_mag": rho, "max_time": tmax, "top_decade_ratio": top,
            "decades": dec, "exceed": exceed, "bound": bound_value, "bound_name": bound_name}
    hz = f"the {horizon:g} s horizon" if math.isfinite(horizon) else "the integration limit"
    if not fin.any():
        info.update(code="never", text=f"NO: none of the {n} runs settled within {hz}.")
        return info
    if frac < 0.99:
        bad = mag[~fin]
        info.update(code="fails",
                    text=(f"NO: {100 * (1 - frac):.1f}% of the {n} runs did not settle within {hz} (the smallest "
                          f"initial error among them is {bad.min():.3g}; {100 * (~fin[mag >= 10]).mean():.0f}% of "
                          f"the runs with initial error >= 10 did not settle)." if (mag >= 10).any() else
                          f"NO: {100 * (1 - frac):.1f}% of the {n} runs did not settle within {hz}."))
        return info
    part = f" ({frac * 100:.2f}% settled)" if frac < 1 else ""
    if exceed:
        info.update(code="exceeds",
                    text=(f"NO: {exceed} settled runs take longer than {bound_name} = {bound_value:.3g} s "
                          f"(max {tmax:.3g} s){part}."))
        return info
    within = f", within {bound_name} = {bound_value:.3g} s" if bound_value is not None else ""
    if not math.isnan(top) and top >= 1.15:
        info.update(code="grows",
                    text=(f"NOT SHOWN: every run settled{within} (max {tmax:.3g} s), but the largest settling time "
                          f"still grows {top:.2f}x from the second-largest to the largest decade of initial error "
                          f"(Spearman rho = {rho:.2f}){part}: no saturation is visible in the sampled range."))
    else:
        info.update(code="bounded",
                    text=(f"YES within the sample: every run settled{within}; the largest settling time is "
                          f"{tmax:.3g} s and it has saturated (largest decade / the one below = {top:.2f}; "
                          f"Spearman rho over all runs = {rho:.2f}){part}."))
    return info


#: a closed-loop run that "settles" later than this fraction of the horizon is not
#: counted as settled in the verdicts: the horizon left is too short to tell it
#: from a periodic steady error that crosses the tolerance now and then
LATE_FRACTION = 0.75


def _confirmed(t, horizon):
    return np.where(t > LATE_FRACTION * horizon, np.inf, t)


def summarize(data, s, bl, bands, extremes):
    """Numbers for CERTIFICATE.md, computed from the per-run data."""
    e0, de0 = data["e0"], data["de0"]
    B = int(data["closed_loop_samples"])
    mag = initial_magnitude(e0[:B], de0[:B])
    mag_r = np.linalg.norm(e0, axis=1)
    T_rec = bl.get(CLOSED_LOOP_BOUND)
    out = {"closed": {}, "reduced": {}, "extremes": extremes, "bands": bands}
    for c in s.configs:
        st = data[f"{c}/status"]
        conv = data[f"{c}/conv"]
        row = {"runs": int(st.size)}
        for code, name in enumerate(STATUS_NAMES):
            row[name] = float((st == code).mean()) if st.size else math.nan
        row["peak_tau_median"] = float(np.median(data[f"{c}/peak_tau"][st == 0])) if (st == 0).any() else math.nan
        tols = []
        for k, tol in enumerate(s.tolerances):
            t = conv[:, k] if conv.size else np.zeros(0)
            fin = np.isfinite(t)
            never = int(((st == 0) & ~fin).sum())
            r = {"tol": tol, "settled": int(fin.sum()), "never": never, "failed": int((st != 0).sum())}
            if fin.any():
                i = int(np.argmax(np.where(fin, t, -1.0)))
                r.update(max=float(t[i]), argmax=i, q50=float(np.median(t[fin])),
                         q99=float(np.quantile(t[fin], 0.99)),
                         late=int((t[fin] > LATE_FRACTION * s.t_final).sum()))
            else:
                r.update(max=math.inf, argmax=-1, q50=math.inf, q99=math.inf, late=0)
            # runs settling after LATE_FRACTION x horizon are reported in "late", not as bound violations
            tc = _confirmed(t, s.t_final)
            finc = np.isfinite(tc)
            r["exceed"] = {name: int((tc[finc] > v).sum()) for name, v in bl.items()}
            worst = {}
            for name, v in bl.items():
                over = np.nonzero(finc & (tc > v))[0]
                if over.size:
                    j = int(over[np.argmax(t[over])])
                    worst[name] = j
            r["worst_over"] = worst
            r["verdict"] = _verdict(mag, _confirmed(t, s.t_final), s.t_final, T_rec, CLOSED_LOOP_BOUND, s.low,
                                    s.high)
            tols.append(r)
        row["tolerances"] = tols
        sg = data[f"{c}/sigma_time"]
        if np.isnan(sg).all():
            row["sigma"] = None
        else:
            fin = np.isfinite(sg)
            row["sigma"] = {"band": bands[c], "settled": int(fin.sum()),
                            "max": float(sg[fin].max()) if fin.any() else math.inf,
                            "argmax": int(np.argmax(np.where(fin, sg, -1.0))) if fin.any() else -1,
                            "q50": float(np.median(sg[fin])) if fin.any() else math.inf,
                            "verdict": _verdict(mag, _confirmed(sg, s.t_final), s.t_final, T_rec,
                                                CLOSED_LOOP_BOUND, s.low, s.high)}
        if f"{c}/dtcheck_status" in data:
            ds = data[f"{c}/dtcheck_status"]
            row["dtcheck"] = {"runs": int(ds.size), "still_failed": int((ds != 0).sum())}
        out["closed"][c] = row
    for surf in SURFACES:
        T = data[f"reduced_{surf}/time"]
        T0 = data[f"reduced_{surf}/time_zero"]
        bname = SURFACE_BOUND[surf]
        bval = bl[bname]
        i0 = int(np.argmax(T0))
        r = {"runs": int(T0.size), "max_zero": float(T0.max()), "argmax_zero": i0, "bound_name": bname,
             "bound": bval, "exceed_zero": int((T0 > bval).sum()),
             "exceed": {name: int((T0 > v).sum()) for name, v in bl.items()},
             "max_tol": [float(T[:, k].max()) for k in range(T.shape[1])],
             "verdict": _verdict(mag_r, T0, math.inf, bval, bname, s.low, s.high)}
        out["reduced"][surf] = r
    # Remark 2: which surface converges fastest, run by run (paired on the same starts)
    T0s = np.stack([data[f"reduced_{x}/time_zero"] for x in SURFACES])
    fastest = np.argmin(T0s, axis=0)
    tie = (T0s == T0s.min(axis=0)).sum(axis=0) > 1
    out["remark2_reduced"] = {x: float(((fastest == i) & ~tie).mean()) for i, x in enumerate(SURFACES)}
    out["remark2_reduced"]["tie"] = float(tie.mean())
    out["remark2_reduced_max"] = {x: float(T0s[i].max()) for i, x in enumerate(SURFACES)}
    surf_cl = [x for x in SURFACES if x in s.configs]
    if surf_cl and B:
        cmp = {}
        levels = [(f"max|e_i| <= {tol:g}", [_confirmed(data[f"{x}/conv"][:, k], s.t_final) for x in surf_cl])
                  for k, tol in enumerate(s.tolerances)]
        levels.append(("||sigma|| band", [_confirmed(data[f"{x}/sigma_time"], s.t_final) for x in surf_cl]))
        for label, arrs in levels:
            Ts = np.stack(arrs)
            some = np.isfinite(Ts).any(axis=0)
            row = {"starts": int(some.sum()),
                   "settled": {x: float(np.isfinite(Ts[i]).mean()) for i, x in enumerate(surf_cl)}}
            if some.any():
                sub = Ts[:, some]                      # inf (not settled) loses against any finite time
                best = sub.min(axis=0)
                winners = sub == best
                tie = winners.sum(axis=0) > 1
                f = np.argmin(sub, axis=0)
                row["fastest"] = {x: float(((f == i) & ~tie).mean()) for i, x in enumerate(surf_cl)}
                row["fastest"]["tie"] = float(tie.mean())
                both = np.isfinite(Ts).all(axis=0)
                row["paired"] = int(both.sum())
                if both.any():
                    row["median"] = {x: float(np.median(Ts[i, both])) for i, x in enumerate(surf_cl)}
            cmp[label] = row
        out["remark2_closed"] = cmp
    return out


def _fmt(v, nd=3):
    if v is None:
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "never"
    if isinstance(v, float) and math.isnan(v):
        return "n/a"
    return f"{v:.{nd}g}" if isinstance(v, float) else str(v)


def _state(data, i):
    e0, de0 = data["e0"][i], data["de0"][i]
    return (f"run {i}: e0 = [{float(e0[0])!r}, {float(e0[1])!r}] rad, "
            f"de0 = [{float(de0[0])!r}, {float(de0[1])!r}] rad/s")


def render_markdown(cert: Certificate) -> str:
    s, d, S, bl = cert.settings, cert.data, cert.summary, cert.bounds
    B = s.closed_loop_samples
    L = []
    L.append("# CERTIFICATE: is the settling time independent of the initial state?\n")
    L.append("Generated by `fixedtime certify` (fixedtime.certify); every number below is computed from the "
             "runs saved in `certificate.npz` beside this file.\n")
    L.append("## Setup\n")
    L.append(f"* {s.samples} initial tracking errors, seed {s.seed}: |e0| [rad] and |de0| [rad/s] drawn "
             f"independently log-uniform in [{s.low:g}, {s.high:g}], directions uniform; q0 = q_d(0) + e0, "
             f"dq0 = dq_d(0) + de0 with the reference (27).")
    L.append(f"* Closed loop: the first {B} samples for each configuration ({', '.join(s.configs)}); paper plant "
             f"(true parameters), nominal model, disturbance (26), RK4 at dt = {s.dt:g} s, horizon "
             f"{s.t_final:g} s, divergence bound |q|, |dq| > {s.bound:g}. FTNSM gains: Section 4, default options "
             f"(theta_switch = {s.theta_switch}); the three surfaces share every gain.")
    L.append("* Reduced sliding dynamics of Theorem 1 (on the surface) from all samples' e0, integrated "
             "adaptively in P = |z|^(1-T3/T4).")
    L.append("* Settling time for a tolerance: first time after which max_i |e_i| stays <= tol until the end of "
             "the horizon (closed loop), or at which max_i |z1_i| <= tol (reduced dynamics, which is monotone). "
             "`never`: did not settle in the horizon (or the run failed).")
    L.append("* ||sigma|| band per configuration: " + ", ".join(
        f"{c} {_fmt(S['bands'][c])}" for c in s.configs)
        + (" (given)" if s.sigma_band is not None else
           " (1.5 x the largest ||sigma|| over the second half of the Table 1 case 1 run; CTC has no sigma)") + ".")
    L.append("\nBounds [s] (fixedtime.bounds, Section 4 gains):\n")
    L.append("| bound | value |\n| --- | --- |")
    for k, v in bl.items():
        L.append(f"| {k} | {v:.4g} |")
    L.append("")
    L.append("## Reduced sliding dynamics (Theorem 1)\n")
    L.append("| surface | runs | max time to tol " + " | ".join(f"{t:g}" for t in s.tolerances)
             + " | max time to z1 = 0 | claimed bound | runs over it | verdict |")
    L.append("| --- " * (6 + len(s.tolerances)) + "|")
    for surf in SURFACES:
        r = S["reduced"][surf]
        L.append(f"| {surf} | {r['runs']} | " + " | ".join(_fmt(x, 4) for x in r["max_tol"])
                 + f" | {r['max_zero']:.4g} | {r['bound_name']} = {r['bound']:.4g} | {r['exceed_zero']} | "
                 + r["verdict"]["code"] + " |")
    L.append("")
    for surf in SURFACES:
        r = S["reduced"][surf]
        L.append(f"* **{surf}**: {r['verdict']['text']} Slowest start: {_state(d, r['argmax_zero'])}.")
    L.append("\nTime to z1 = 0 from very large starts along (1, 1) (does it saturate?):\n")
    L.append("| surface | " + " | ".join(f"|z0| = {m:g}" for m in next(iter(S["extremes"].values())))
             + " |\n| --- " + "| --- " * len(next(iter(S["extremes"].values()))) + "|")
    for surf, row in S["extremes"].items():
        L.append(f"| {surf} | " + " | ".join(f"{v:.4g}" for v in row.values()) + " |")
    L.append("\nRemark 2 on the reduced dynamics (same starts): fraction of starts where each surface reaches "
             "z1 = 0 first: " + ", ".join(f"{k} {100 * v:.1f}%" for k, v in S["remark2_reduced"].items())
             + "; largest time to 0: " + ", ".join(f"{k} {v:.3g} s" for k, v in S["remark2_reduced_max"].items())
             + ".\n")
    L.append("## Closed loop\n")
    L.append("| configuration | runs | ok | diverged | non-finite | failed runs still failing at dt/10 | "
             "median peak torque of ok runs [N m] |")
    L.append("| --- | --- | --- | --- | --- | --- | --- |")
    for c in s.configs:
        r = S["closed"][c]
        dc = r.get("dtcheck")
        dtxt = f"{dc['still_failed']} of {dc['runs']}" if dc and dc["runs"] else "-"
        L.append(f"| {c} | {r['runs']} | {100 * r['ok']:.1f}% | {100 * r['diverged']:.1f}% | "
                 f"{100 * r['non-finite']:.1f}% | {dtxt} | {_fmt(r['peak_tau_median'])} |")
    L.append("\n(dt/10 check: up to %d failed runs per configuration re-run at dt = %g s over %g s; a run that no "
             "longer fails there failed because of the 1 ms step, not the control law.)\n"
             % (s.dt_check_runs, s.dt / 10, min(s.t_final, 2.0)))
    L.append("| configuration | tol [rad] | settled | never (ok run) | failed run | median [s] | 99% [s] | max [s] | "
             "settled after 0.75 horizon | runs over the paper's T | verdict |")
    L.append("| --- " * 11 + "|")
    for c in s.configs:
        for r in S["closed"][c]["tolerances"]:
            over = r["exceed"].get(CLOSED_LOOP_BOUND, "-")
            L.append(f"| {c} | {r['tol']:g} | {r['settled']} | {r['never']} | {r['failed']} | {_fmt(r['q50'])} | "
                     f"{_fmt(r['q99'])} | {_fmt(r['max'])} | {r['late']} | {over} | {r['verdict']['code']} |")
        sg = S["closed"][c]["sigma"]
        if sg:
            L.append(f"| {c} | ||sigma|| <= {sg['band']:.3g} | {sg['settled']} | | | {_fmt(sg['q50'])} | | "
                     f"{_fmt(sg['max'])} | | | {sg['verdict']['code']} |")
    L.append("")
    L.append("### Bounds exceeded (closed loop; settled runs only, 'never' runs counted above)\n")
    any_over = False
    for c in s.configs:
        for r in S["closed"][c]["tolerances"]:
            if not r["worst_over"]:
                continue
            any_over = True
            k = s.tolerances.index(r["tol"])
            counts = ", ".join(f"{name} ({bl[name]:.3g} s): {r['exceed'][name]}" for name in r["worst_over"])
            j = r["worst_over"][min(r["worst_over"], key=lambda nm: bl[nm])]
            L.append(f"* {c}, tol {r['tol']:g}: runs over {counts}; slowest {d[f'{c}/conv'][j, k]:.4g} s from "
                     f"{_state(d, j)}")
    if not any_over:
        L.append("* none")
    L.append("")
    L.append("### Slowest settled run per configuration and tolerance (rerun with q0 = q_d(0) + e0, "
             "dq0 = dq_d(0) + de0)\n")
    for c in s.configs:
        for r in S["closed"][c]["tolerances"]:
            if r["argmax"] >= 0:
                L.append(f"* {c}, tol {r['tol']:g}: {r['max']:.4g} s from {_state(d, r['argmax'])}")
    L.append("")
    L.append("## Verdicts: 'settling time independent of the initial state'\n")
    L.append(f"Closed-loop verdicts test the paper's claim T = T_bar + T_sigma ~ {bl.get(CLOSED_LOOP_BOUND, 21.0):g} s; "
             f"a run that settles after {LATE_FRACTION:g} x the horizon ({LATE_FRACTION * s.t_final:g} s) counts as "
             "not settled there (too little horizon is left to tell it from a periodic steady error). "
             "Reduced-dynamics verdicts test each surface's own bound. A fixed-time settling time may grow with "
             "the initial error, but must stay below one bound: 'bounded' needs every run settled, none over the "
             "bound, and the largest settling time no longer growing between the two largest decades (< 1.15x).\n")
    for c in s.configs:
        for r in S["closed"][c]["tolerances"]:
            L.append(f"* closed loop **{c}**, tol {r['tol']:g} rad: {r['verdict']['text']}")
        sg = S["closed"][c]["sigma"]
        if sg:
            L.append(f"* closed loop **{c}**, ||sigma|| band {sg['band']:.3g}: {sg['verdict']['text']}")
    for surf in SURFACES:
        L.append(f"* reduced dynamics **{surf}** (time to z1 = 0): {S['reduced'][surf]['verdict']['text']}")
    if "remark2_closed" in S:
        L.append("\n## Remark 2: does the proposed surface converge fastest?\n")
        L.append(f"* Reduced dynamics: {_remark2_line(S['remark2_reduced'])}")
        for label, v in S["remark2_closed"].items():
            txt = ", ".join(f"{k} settled {100 * x:.1f}%" for k, x in v["settled"].items())
            if v["starts"]:
                txt += "; fastest (not settled counts as slowest, over the " + str(v["starts"]) + \
                    " starts where any settled): " + _remark2_line(v["fastest"])
                if v.get("median"):
                    txt += f"; median over the {v['paired']} starts where all settled: " + \
                        ", ".join(f"{k} {x:.3g} s" for k, x in v["median"].items())
            L.append(f"* Closed loop, {label}: {txt}.")
    L.append("\n## Decades (closed loop, first tolerance)\n")
    L.append("| configuration | decade of ||(e0, de0)|| | runs | settled | median [s] | max [s] |")
    L.append("| --- | --- | --- | --- | --- | --- |")
    for c in s.configs:
        for row in S["closed"][c]["tolerances"][0]["verdict"].get("decades", []):
            L.append(f"| {c} | [1e{row['decade']}, 1e{row['decade'] + 1}) | {row['runs']} | "
                     f"{100 * row['settled']:.1f}% | {_fmt(row['median'])} | {_fmt(row['max'])} |")
    L.append("")
    if cert.files:
        L.append("Figures: " + ", ".join(f"`{Path(f).name}`" for f in cert.files if str(f).endswith(".png")) + ".\n")
    return "\n".join(L) + "\n"


def _remark2_line(frac):
    frac = dict(frac)
    tie = frac.pop("tie", 0.0)
    best = max(frac, key=frac.get)
    return (", ".join(f"{k} fastest in {100 * v:.1f}%" for k, v in frac.items())
            + f", tied (e.g. all within the tolerance from t = 0) in {100 * tie:.1f}%"
            + f" -> {'the proposed ftnsm surface is' if best == 'ftnsm' else best + ' is'} fastest most often")


# ---------------------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------------------
_BOUND_STYLE = {
    "Theorem 1 (15)": dict(color="k", ls="-"),
    "Remark 2 T_a": dict(color="tab:red", ls="--"),
    "Remark 2 T_b printed": dict(color="tab:purple", ls="-."),
    "Remark 2 T_b derived": dict(color="tab:olive", ls=":"),
    "T_bar+T_sigma (reconstructed, min over l)": dict(color="tab:brown", ls="--"),
    "T_bar+T_sigma (reconstructed, max over l)": dict(color="tab:brown", ls=":"),
    "paper's T = T_bar+T_sigma claim": dict(color="tab:gray", ls="-"),
}


def _quantile_curves(x, y, edges, qs=(0.5, 0.9, 1.0)):
    """Per log-bin of x the quantiles of y (inf counts as not settled: a bin
    with more than 1-q of its runs unsettled has no q-quantile)."""
    centers, curves = [], {q: [] for q in qs}
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (x >= lo) & (x < hi)
        if m.sum() < 5:
            continue
        centers.append(math.sqrt(lo * hi))
        v = np.sort(y[m])
        for q in qs:
            j = min(int(math.ceil(q * v.size)) - 1, v.size - 1)
            curves[q].append(v[max(j, 0)])
    return np.array(centers), {q: np.array(c) for q, c in curves.items()}


_FLOOR = 5e-3  # s: runs already within tolerance at t = 0 are drawn here on the log axis


def _panel(ax, x, y, horizon, bl, title, xlabel, show_bounds=True, color="tab:blue", logy=False):
    fin = np.isfinite(y)
    yy = np.maximum(y, _FLOOR) if logy else y
    ax.scatter(x[fin], yy[fin], s=3, alpha=0.35, color=color, lw=0, rasterized=True)
    top = (horizon * 1.25 if logy else horizon * 1.08) if math.isfinite(horizon) else None
    if (~fin).any() and top is not None:
        ax.scatter(x[~fin], np.full((~fin).sum(), top), s=6, marker="x", color="tab:red", lw=0.6,
                   label="did not settle / failed (drawn above the horizon)")
    edges = np.logspace(math.log10(max(x.min(), 1e-12)), math.log10(x.max()) + 1e-9, 16)
    c, curves = _quantile_curves(x, yy, edges)
    for q, ls in zip(curves, ("-", "--", ":")):
        v = curves[q]
        if v.size:
            ok = np.isfinite(v)
            ax.plot(c[ok], v[ok], ls, color="navy", lw=1.4, label=f"{'max' if q == 1 else f'{int(q * 100)}%'} per bin")
    ymax = (top * (1.6 if logy else 1.04)) if top is not None else None
    if show_bounds:
        for name, v in bl.items():
            off = " (above the plot in some panels)" if ymax is not None and v > ymax else ""
            ax.axhline(v, lw=1.0, label=f"{name} = {v:.3g} s{off}", **_BOUND_STYLE.get(name, {}))
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("settling time [s]")
    if (~fin).any() and top is not None:
        title += f"\n{100 * (~fin).mean():.1f}% did not settle / failed"
    ax.set_title(title, fontsize=9)
    if top is not None:
        ax.axhline(horizon, color="0.6", lw=0.6)
        if logy:
            ax.set_yscale("log")
            ax.set_ylim(_FLOOR * 0.7, ymax)
        else:
            ax.set_ylim(-0.02 * top, ymax)
    ax.grid(alpha=0.3)


def make_figures(cert, folder):
    """Write the certificate's figures into ``folder``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s, d, bl = cert.settings, cert.data, cert.bounds
    B = s.closed_loop_samples
    files = []
    mag = initial_magnitude(d["e0"][:B], d["de0"][:B])
    mag_r = np.linalg.norm(d["e0"], axis=1)

    def save(fig, name):
        path = Path(folder) / name
        with atomic_path(path, suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, format="png")
        plt.close(fig)
        files.append(path)

    # closed loop: one row per tolerance (+ sigma), one column per configuration
    if B and s.configs:
        rows = len(s.tolerances) + 1
        cols = len(s.configs)
        fig, axes = plt.subplots(rows, cols, figsize=(3.8 * cols, 3.2 * rows), squeeze=False, sharex=True)
        for j, c in enumerate(s.configs):
            for k, tol in enumerate(s.tolerances):
                _panel(axes[k, j], mag, d[f"{c}/conv"][:, k], s.t_final, bl, f"{c}: max|e_i| <= {tol:g} rad",
                       "||(e0, de0)||", logy=True)
            sg = d[f"{c}/sigma_time"]
            ax = axes[-1, j]
            if np.isnan(sg).all():
                ax.text(0.5, 0.5, f"{c}: no sliding variable", ha="center", va="center", transform=ax.transAxes)
                ax.set_axis_off()
            else:
                _panel(ax, mag, sg, s.t_final, bl, f"{c}: ||sigma|| <= {float(d[f'{c}/sigma_band']):.3g}",
                       "||(e0, de0)||", logy=True)
        h, lab = [], []
        for ax in axes.ravel():
            for hh, ll in zip(*ax.get_legend_handles_labels()):
                if ll.split(" = ")[0] not in [x.split(" = ")[0] for x in lab]:
                    h.append(hh)
                    lab.append(ll)
        fig.legend(h, lab, loc="lower center", ncol=4, fontsize=8, frameon=False)
        fig.suptitle(f"Closed loop, {B} starts per configuration, horizon {s.t_final:g} s (grey line); red x: did "
                     f"not settle or failed; runs within tolerance from t = 0 drawn at {_FLOOR * 1e3:g} ms", fontsize=11)
        fig.tight_layout(rect=(0, 0.07, 1, 0.97))
        save(fig, "certify_closed_loop.png")

    # reduced dynamics: one panel per surface
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.8), squeeze=False, sharey=True)
    colors = ("tab:green", "tab:orange", "tab:blue")
    for j, surf in enumerate(SURFACES):
        ax = axes[0, j]
        T = d[f"reduced_{surf}/time"]
        T0 = d[f"reduced_{surf}/time_zero"]
        for k, tol in enumerate(s.tolerances):
            ax.scatter(mag_r, T[:, k], s=2, alpha=0.3, lw=0, color=colors[k % 3], rasterized=True,
                       label=f"max|z1_i| <= {tol:g}")
        sub = {k: v for k, v in bl.items() if "T_bar" not in k}
        _panel(ax, mag_r, T0, math.inf, sub, f"reduced dynamics, surface {surf} ({SURFACE_BOUND[surf]} claimed)",
               "||e0|| [rad]", color="k")
        ax.set_ylim(-0.3, 1.1 * max(max(sub.values()), np.nanmax(T0)))
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=5, fontsize=8, frameon=False, markerscale=4)
    fig.suptitle(f"Reduced sliding dynamics of Theorem 1 from {s.samples} starts: time to tolerance (colours) and "
                 f"to z1 = 0 (black)", fontsize=11)
    fig.tight_layout(rect=(0, 0.13, 1, 0.95))
    save(fig, "certify_reduced.png")

    # Remark 2 overlay: median and max per bin, every surface, both levels
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.0), squeeze=False)
    sc = {"ftnsm": "tab:blue", "huang_jia": "tab:red", "ni": "tab:green"}
    ax = axes[0, 0]
    edges = np.logspace(math.log10(mag_r.min()), math.log10(mag_r.max()) + 1e-9, 16)
    for surf in SURFACES:
        c, cur = _quantile_curves(mag_r, d[f"reduced_{surf}/time_zero"], edges)
        ax.plot(c, cur[0.5], "-", color=sc[surf], label=f"{surf} median")  # noqa: E501
        ax.plot(c, cur[1.0], ":", color=sc[surf], label=f"{surf} max")
    for name in ("Theorem 1 (15)", "Remark 2 T_a", "Remark 2 T_b printed"):
        ax.axhline(bl[name], lw=0.8, label=f"{name} = {bl[name]:.3g} s", **_BOUND_STYLE[name])
    ax.set_xscale("log")
    ax.set_xlabel("||e0|| [rad]")
    ax.set_ylabel("time to z1 = 0 [s]")
    ax.set_title("Reduced dynamics (on the surface)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    surf_cl = [x for x in SURFACES if x in s.configs]
    panels = [(axes[0, 1], "conv", f"time to max|e_i| <= {s.tolerances[0]:g} rad [s]",
               f"Closed loop, tolerance {s.tolerances[0]:g} rad"),
              (axes[0, 2], "sigma_time", "time to ||sigma|| band [s]", "Closed loop, ||sigma|| into its band")]
    for ax, fld, ylab, title in panels:
        if not (surf_cl and B):
            ax.set_axis_off()
            continue
        edges = np.logspace(math.log10(mag.min()), math.log10(mag.max()) + 1e-9, 13)
        for surf in surf_cl:
            y = d[f"{surf}/{fld}"]
            y = _confirmed(y[:, 0] if y.ndim == 2 else y, s.t_final)
            c, cur = _quantile_curves(mag, np.maximum(y, _FLOOR), edges)
            for q, ls in ((0.5, "-"), (1.0, ":")):
                ok = np.isfinite(cur[q])
                ax.plot(c[ok], cur[q][ok], ls, color=sc[surf], label=f"{surf} {'median' if q == 0.5 else 'max'}")
            ax.plot([], [], " ", label=f"{surf}: {100 * np.isfinite(y).mean():.1f}% settled before "
                                       f"{LATE_FRACTION * s.t_final:g} s")
        ax.set_xscale("log")
        ax.set_xlabel("||(e0, de0)||")
        ax.set_ylabel(ylab)
        ax.set_yscale("log")
        ax.set_title(title + "\n(median / max per bin, drawn while half / all of the bin settled)", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Remark 2: which sliding variable converges fastest under the same gains?", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.94))
    save(fig, "certify_remark2.png")
    return files
