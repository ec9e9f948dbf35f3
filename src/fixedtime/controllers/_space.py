"""The machinery of the tuning search spaces: :class:`Param`, :class:`SearchSpace` and
:func:`tie_joints` (it imports no controller, so every controller module can use it;
:mod:`fixedtime.controllers.spaces` is the public face)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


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
