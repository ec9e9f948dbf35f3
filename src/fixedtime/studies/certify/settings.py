"""What a certificate runs: the frozen settings and the sampled initial errors."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from ...status import STATUS_VALUES, Status

SURFACES = ("ftnsm", "huang_jia", "ni")

#: closed-loop configurations: name -> (controller, settings for make_controller)
CLOSED_LOOP_CONFIGS = {
    "ftnsm": ("ftnsm", {"surface": "ftnsm"}),
    "huang_jia": ("ftnsm", {"surface": "huang_jia"}),
    "ni": ("ftnsm", {"surface": "ni"}),
    "ctc": ("ctc", {}),
    "anftsmc": ("anftsmc", {}),
}

#: The status codes stored in the chunks: the kernels' own codes of :class:`fixedtime.Status`.
STATUS_CODES = {s.value: s.code for s in Status}
STATUS_NAMES = STATUS_VALUES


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


