"""Search spaces of the controllers' gains, for tuning (``fixedtime.tuning``).

Each controller class reaches its space through its ``tuning_space`` class
method (``AdaptiveFTNSM.tuning_space()`` is :func:`ftnsm_space`); the builders
live here, beside the :class:`SearchSpace` machinery, and each space is built
from (and validated by) its gains dataclass. :func:`search_space` and
:func:`robot_space` find a space by controller name through the registry.

A space is a list of :class:`Param` (the tuner's coordinates: name, range,
log scale, integer or float) and a map ``build(params) -> gain kwargs`` that
turns coordinates into gains. Validity rules that a box cannot express are
built into the coordinates, so that every point of the box is a valid gain set:

* odd integers: ``Theta2 = 2 k + 1`` with integer ``k``;
* orderings: ``Theta1 = Theta2 + 2 gap`` with integer ``gap >= 1`` (so
  Theta1 > Theta2, both odd), ``Theta4 = Theta3 + 2 gap`` (Theta4 > Theta3),
  ``phi1 = phi2 + 2 gap``; ANFTSMC ``alpha = beta + gap`` with ``gap > 0``;
* open intervals: ``0 < varphi < 1``, ``1 < beta < 2`` by bounds strictly inside;
* positivity: every other range has a positive lower bound.

``encode(gains)`` maps a gain set back to coordinates (used to start a study
from the paper's gains); it raises ``ValueError`` if the gains lie outside
the box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .anftsmc import ANFTSMCGains
from .ctc import CTCGains
from .ftnsm import FTNSMGains


@dataclass(frozen=True)
class Param:
    """One coordinate of a search space: ``low <= value <= high``."""

    name: str
    low: float
    high: float
    log: bool = False
    integer: bool = False
    doc: str = ""

    def __post_init__(self):
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low < self.high):
            raise ValueError(f"Param {self.name}: need finite low < high, got {self.low}, {self.high}")
        if self.log and self.low <= 0:
            raise ValueError(f"Param {self.name}: a log-scale range needs low > 0")

    def sample(self, rng: np.random.Generator):
        """A uniform (or log-uniform) random value, for tests and random starts."""
        if self.integer:
            return int(rng.integers(int(self.low), int(self.high) + 1))
        if self.log:
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    def contains(self, v) -> bool:
        return self.low - 1e-12 <= v <= self.high + 1e-12 and (not self.integer or float(v).is_integer())


@dataclass(frozen=True)
class SearchSpace:
    """The tunable gains of one controller: coordinates and their map to gains."""

    controller: str
    gains_class: type
    params: tuple
    build: Callable[[dict], dict]
    encode_fn: Callable[[object], dict]
    rules: tuple = ()

    @property
    def names(self):
        return tuple(p.name for p in self.params)

    def gains(self, params: dict):
        """The gains dataclass at coordinates ``params`` (validated by the dataclass)."""
        missing = set(self.names) - set(params)
        if missing:
            raise ValueError(f"{self.controller} search space: missing coordinates {sorted(missing)}")
        return self.gains_class(**self.build(params))

    def gain_settings(self, params: dict) -> dict:
        """The gains at ``params`` as a flat {gain name: value} table (TOML-ready)."""
        kw = self.build(params)
        g = self.gains_class(**kw)
        return {k: _plain(getattr(g, k)) for k in kw}

    def encode(self, gains) -> dict:
        """Coordinates of a gain set (e.g. the paper's); ValueError if outside the box."""
        out = self.encode_fn(gains)
        for p in self.params:
            if not p.contains(out[p.name]):
                raise ValueError(f"{self.controller} gain coordinate {p.name}={out[p.name]!r} lies outside "
                                 f"the search range [{p.low}, {p.high}]")
        return out

    def sample(self, rng: np.random.Generator) -> dict:
        return {p.name: p.sample(rng) for p in self.params}

    def suggest(self, trial) -> dict:
        """Ask an Optuna trial for every coordinate; returns the coordinates."""
        out = {}
        for p in self.params:
            if p.integer:
                out[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high))
            else:
                out[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
        return out


def _plain(v):
    if isinstance(v, tuple):
        return [float(x) for x in v]
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return int(v)
    return float(v)


def _pair(v, n=2):
    arr = np.asarray(v, dtype=float)
    return np.broadcast_to(arr, (n,)).tolist() if arr.ndim == 0 else arr.tolist()


# --- CTC -----------------------------------------------------------------------

def _ctc_build(p):
    return {"Kp": (p["Kp1"], p["Kp2"]), "Kd": (p["Kd1"], p["Kd2"])}


def _ctc_encode(g: CTCGains):
    kp, kd = g.per_joint(2)
    return {"Kp1": float(kp[0]), "Kp2": float(kp[1]), "Kd1": float(kd[0]), "Kd2": float(kd[1])}


def ctc_space() -> SearchSpace:
    """CTC (standard form): per-joint Kp in [1, 1e4] 1/s^2 and Kd in [0.5, 500] 1/s, log scale."""
    params = (Param("Kp1", 1.0, 1e4, log=True, doc="Kp of joint 1 [1/s^2]"),
              Param("Kp2", 1.0, 1e4, log=True, doc="Kp of joint 2 [1/s^2]"),
              Param("Kd1", 0.5, 500.0, log=True, doc="Kd of joint 1 [1/s]"),
              Param("Kd2", 0.5, 500.0, log=True, doc="Kd of joint 2 [1/s]"))
    return SearchSpace("ctc", CTCGains, params, _ctc_build, _ctc_encode, ("Kp > 0", "Kd > 0"))


# --- FTNSM ---------------------------------------------------------------------

_FTNSM_LOG = {  # name: (low, high), log scale
    "Lambda_a": (0.05, 20.0), "Lambda_b": (0.05, 20.0),
    "a1_1": (0.05, 50.0), "a1_2": (0.05, 50.0), "a2_1": (0.05, 50.0), "a2_2": (0.05, 50.0),
    "Delta": (1e-3, 0.2), "Psi": (0.01, 2.0), "nu": (0.1, 20.0),
    "alpha3": (0.01, 200.0), "alpha4": (0.01, 200.0), "alpha5": (0.01, 200.0),
    "Gamma": (1e-3, 0.5), "ell1": (0.01, 50.0), "ell2": (0.01, 50.0), "d1": (0.01, 20.0), "d2": (0.01, 20.0),
}


def _ftnsm_build(p):
    T2 = 2 * int(p["Theta2_k"]) + 1
    T3 = 2 * int(p["Theta3_k"]) + 1
    P2 = 2 * int(p["phi2_k"]) + 1
    kw = {"Lambda_a": p["Lambda_a"], "Lambda_b": p["Lambda_b"], "Lambda_c": p["Lambda_c"],
          "Theta1": T2 + 2 * int(p["Theta1_gap"]), "Theta2": T2,
          "Theta3": T3, "Theta4": T3 + 2 * int(p["Theta4_gap"]),
          "a1": (p["a1_1"], p["a1_2"]), "a2": (p["a2_1"], p["a2_2"]), "Delta": p["Delta"],
          "phi1": P2 + 2 * int(p["phi1_gap"]), "phi2": P2, "varphi": p["varphi"]}
    for k in ("Psi", "nu", "mu", "alpha3", "alpha4", "alpha5", "Gamma", "ell1", "ell2", "d1", "d2"):
        kw[k] = p[k]
    return kw


def _ftnsm_encode(g: FTNSMGains):
    a1 = g.per_joint("a1", 2)
    a2 = g.per_joint("a2", 2)
    D = g.per_joint("Delta", 2)
    if D[0] != D[1]:
        raise ValueError("the FTNSM search space uses one Delta for both joints")
    out = {"Lambda_a": g.Lambda_a, "Lambda_b": g.Lambda_b, "Lambda_c": g.Lambda_c,
           "Theta2_k": (g.Theta2 - 1) // 2, "Theta1_gap": (g.Theta1 - g.Theta2) // 2,
           "Theta3_k": (g.Theta3 - 1) // 2, "Theta4_gap": (g.Theta4 - g.Theta3) // 2,
           "a1_1": float(a1[0]), "a1_2": float(a1[1]), "a2_1": float(a2[0]), "a2_2": float(a2[1]),
           "Delta": float(D[0]), "phi2_k": (g.phi2 - 1) // 2, "phi1_gap": (g.phi1 - g.phi2) // 2,
           "varphi": g.varphi}
    for k in ("Psi", "nu", "mu", "alpha3", "alpha4", "alpha5", "Gamma", "ell1", "ell2", "d1", "d2"):
        out[k] = getattr(g, k)
    return out


def ftnsm_space() -> SearchSpace:
    """Adaptive FTNSM: 26 coordinates (odd integers and orderings built in)."""
    params = [Param("Lambda_a", *_FTNSM_LOG["Lambda_a"], log=True),
              Param("Lambda_b", *_FTNSM_LOG["Lambda_b"], log=True),
              Param("Lambda_c", 1.0, 5.0, doc="Lambda_c >= 1 keeps chi_dot bounded"),
              Param("Theta2_k", 0, 7, integer=True, doc="Theta2 = 2 k + 1 (1..15)"),
              Param("Theta1_gap", 1, 5, integer=True, doc="Theta1 = Theta2 + 2 gap"),
              Param("Theta3_k", 0, 7, integer=True, doc="Theta3 = 2 k + 1 (1..15)"),
              Param("Theta4_gap", 1, 5, integer=True, doc="Theta4 = Theta3 + 2 gap"),
              Param("phi2_k", 0, 7, integer=True, doc="phi2 = 2 k + 1 (1..15)"),
              Param("phi1_gap", 1, 5, integer=True, doc="phi1 = phi2 + 2 gap"),
              Param("varphi", 0.05, 0.95, doc="0 < varphi < 1"),
              Param("mu", 0.5, 6.0)]
    for name in ("a1_1", "a1_2", "a2_1", "a2_2", "Delta", "Psi", "nu", "alpha3", "alpha4", "alpha5",
                 "Gamma", "ell1", "ell2", "d1", "d2"):
        params.append(Param(name, *_FTNSM_LOG[name], log=True))
    rules = ("Theta1 > Theta2, Theta4 > Theta3, phi1 > phi2, all odd", "0 < varphi < 1",
             "Lambda_c >= 1", "every other gain > 0", "Delta shared by both joints")
    return SearchSpace("ftnsm", FTNSMGains, tuple(params), _ftnsm_build, _ftnsm_encode, rules)


# --- ANFTSMC -------------------------------------------------------------------

def _anftsmc_build(p):
    return {"beta": p["beta"], "alpha": p["beta"] + p["alpha_gap"],
            "alpha1": (p["alpha1_1"], p["alpha1_2"]), "alpha2": (p["alpha2_1"], p["alpha2_2"]),
            "k": (p["k_1"], p["k_2"]), "xi": p["xi"], "lambda0": p["lambda0"], "lambda1": p["lambda1"],
            "lambda2": p["lambda2"], "epsilon": p["epsilon"]}


def _anftsmc_encode(g: ANFTSMCGains):
    out = {"beta": g.beta, "alpha_gap": g.alpha - g.beta}
    for name in ("alpha1", "alpha2", "k"):
        v = _pair(getattr(g, name))
        out[f"{name}_1"], out[f"{name}_2"] = v
    for name in ("xi", "lambda0", "lambda1", "lambda2"):
        v = _pair(getattr(g, name))
        if v[0] != v[1]:
            raise ValueError(f"the ANFTSMC search space uses one {name} for both joints")
        out[name] = v[0]
    out["epsilon"] = g.epsilon
    return out


def anftsmc_space() -> SearchSpace:
    """ANFTSMC: 13 coordinates; 1 < beta < 2 and alpha > beta built in."""
    params = (Param("beta", 1.05, 1.95, doc="1 < beta < 2"),
              Param("alpha_gap", 0.02, 3.0, log=True, doc="alpha = beta + gap > beta"),
              Param("alpha1_1", 0.05, 50.0, log=True), Param("alpha1_2", 0.05, 50.0, log=True),
              Param("alpha2_1", 0.05, 50.0, log=True), Param("alpha2_2", 0.05, 50.0, log=True),
              Param("k_1", 0.5, 1000.0, log=True), Param("k_2", 0.5, 1000.0, log=True),
              Param("xi", 0.01, 50.0, log=True),
              Param("lambda0", 1e-4, 1.0, log=True), Param("lambda1", 1e-4, 1.0, log=True),
              Param("lambda2", 1e-4, 1.0, log=True),
              Param("epsilon", 1e-3, 0.5, log=True, doc="tanh boundary layer"))
    rules = ("1 < beta < 2", "alpha > beta", "every other gain > 0", "xi, lambda0..2 shared by both joints")
    return SearchSpace("anftsmc", ANFTSMCGains, params, _anftsmc_build, _anftsmc_encode, rules)


def search_space(controller: str) -> SearchSpace:
    """The two-joint search space of the registered controller ``controller``
    (its class's :meth:`~fixedtime.controllers.base.ControllerBase.search_space`)."""
    from .registry import is_registered, lookup, tunable_names

    if not is_registered(controller) or not lookup(controller).has_search_space():
        raise ValueError(f"no search space for controller {controller!r}; available: {', '.join(tunable_names())}")
    return lookup(controller).search_space(2)


# --- robots: one value per gain for every joint ----------------------------------

def robot_space(controller: str) -> SearchSpace:
    """The search space of ``controller`` for a robot of any number of joints:
    its two-joint space with each per-joint pair of its class's ``SHARED_GAINS``
    (CTC Kp, Kd; ANFTSMC alpha1, alpha2, k; FTNSM a1, a2) tied into one coordinate
    that every joint shares (:func:`tie_joints`)."""
    search_space(controller)  # ValueError naming the tunable controllers
    from .registry import lookup

    return lookup(controller).search_space(None)


def tie_joints(base: SearchSpace, pairs: dict) -> SearchSpace:
    """``base`` with each per-joint pair {gain: (coordinate 1, coordinate 2)} tied
    into one coordinate ``gain`` with the range of the first. Gains come out as
    scalars, which the controllers apply to every joint. ``encode`` of a gain set
    whose pair differs (the paper's a1 = (1.6, 1.7)) gives the pair's mean: the
    shared value nearest to it."""
    if not pairs:
        return base
    drop = {a for pr in pairs.values() for a in pr}
    params = [p for p in base.params if p.name not in drop]
    for name, (a, _) in pairs.items():
        pa = next(p for p in base.params if p.name == a)
        params.append(Param(name, pa.low, pa.high, log=pa.log, integer=pa.integer,
                            doc=f"{name}, one value for every joint"))

    def build(p):
        q = dict(p)
        for name, (a, b) in pairs.items():
            q[a] = q[b] = q.pop(name)
        kw = base.build(q)
        for name in pairs:
            kw[name] = kw[name][0]
        return kw

    def encode(g):
        out = base.encode_fn(g)
        for name, (a, b) in pairs.items():
            va, vb = out.pop(a), out.pop(b)
            out[name] = va if va == vb else 0.5 * (va + vb)
        return out

    return SearchSpace(base.controller, base.gains_class, tuple(params), build, encode, base.rules)
