"""What the explorer simulates, without any web code.

:class:`ExploreConfig` is one configuration (controller, its options and
gains, the case or initial state, disturbance scale, torque limit, noise,
control period). :func:`run_config` builds the controller through
:func:`fixedtime.controllers.factory.make_controller`, so every gain rule is
the gains dataclass's own, and runs the compiled :func:`fixedtime.simulate`.
:func:`to_command` writes the equivalent ``fixedtime simulate`` line and
:func:`gains_toml` the file that ``simulate --gains`` reads.
"""

from __future__ import annotations

import shlex
import tempfile
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from .. import paper
from ..controllers.factory import CONTROLLERS, make_controller
from ..disturbances import ScaledDisturbance
from ..simulate import simulate

#: control periods offered [s]; None = continuous (controller at every RK stage)
CONTROL_PERIODS = (None, 0.001, 0.002, 0.005, 0.01, 0.02)
DT = paper.DT
N_DOF = 2


@dataclass(frozen=True)
class GainSpec:
    """One input of the explorer: a gain (or one joint of a per-joint gain)."""

    key: str          # widget key: the gain name, or name + "[i]" for joint i
    gain: str         # the gains dataclass field
    joint: int | None  # None: one value for every joint
    default: float
    odd: bool         # an odd integer (slider with step 2)


def gain_specs(controller: str) -> list:
    """The inputs for ``controller``, read from its gains dataclass: odd-integer
    fields (``ODD``) become odd-only sliders; a per-joint field whose default
    differs per joint (FTNSM a1, a2) gets one input per joint; every other
    field one number."""
    _, gcls = CONTROLLERS[controller]
    g0 = gcls()
    odd = set(getattr(gcls, "ODD", ()))
    out = []
    for f in fields(gcls):
        v = getattr(g0, f.name)
        if v is None and hasattr(g0, "per_joint"):
            vals = g0.per_joint(f.name, N_DOF)
            out += [GainSpec(f"{f.name}[{i}]", f.name, i, float(vals[i]), False) for i in range(N_DOF)]
        elif isinstance(v, tuple):
            out += [GainSpec(f"{f.name}[{i}]", f.name, i, float(v[i]), False) for i in range(len(v))]
        else:
            out.append(GainSpec(f.name, f.name, None, float(v), f.name in odd))
    # the adaptive estimates' initial values (h1_hat(0), h2_hat(0)): a controller field, not a
    # gain, but set the same way (``--set h0=h1,h2``) and checked by the controller (>= 0)
    cls, _ = CONTROLLERS[controller]
    h0 = getattr(cls, "h0", None)
    if isinstance(h0, tuple):
        out += [GainSpec(f"h0[{i}]", "h0", i, float(v), False) for i, v in enumerate(h0)]
    return out


def default_options(controller: str) -> dict:
    cls, _ = CONTROLLERS[controller]
    return {k: v[0] for k, v in cls.OPTIONS.items()}


def default_gains(controller: str) -> dict:
    """{widget key: value} at the dataclass defaults."""
    return {s.key: (int(s.default) if s.odd else s.default) for s in gain_specs(controller)}


@dataclass(frozen=True)
class ExploreConfig:
    controller: str = "ftnsm"
    options: dict = field(default_factory=dict)   # option -> value; missing = default
    gains: dict = field(default_factory=dict)     # widget key -> value; missing = default
    case: int = 1
    q0: tuple | None = None                       # overrides ``case``
    disturbance_scale: float = 1.0
    torque_limit: float | None = None             # N m, every joint; None = unlimited
    noise_q: float = 0.0                          # std of noise on measured q [rad]
    control_period: float | None = None           # s; None = continuous
    t_final: float = paper.T_FINAL
    seed: int = 0

    def with_(self, **kw) -> "ExploreConfig":
        return replace(self, **kw)

    def gain_values(self) -> dict:
        """{gain field: value} for make_controller: per-joint inputs joined into tuples."""
        vals = {**default_gains(self.controller), **self.gains}
        out = {}
        for s in gain_specs(self.controller):
            v = vals[s.key]
            if s.joint is None:
                out[s.gain] = v
            else:
                out.setdefault(s.gain, {})[s.joint] = v
        return {k: tuple(v[i] for i in sorted(v)) if isinstance(v, dict) else v for k, v in out.items()}

    def settings(self) -> dict:
        """Controller options and gains as ``make_controller`` settings."""
        return {**default_options(self.controller), **self.options, **self.gain_values()}

    def changed_settings(self) -> dict:
        """Only the settings that differ from the controller's defaults (for the command line)."""
        base = {**default_options(self.controller), **_gain_fields_default(self.controller)}
        return {k: v for k, v in self.settings().items() if not _same(v, base.get(k))}


def _gain_fields_default(controller):
    return ExploreConfig(controller=controller).gain_values()


def _same(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        return np.shape(a) == np.shape(b) and bool(np.all(np.asarray(a) == np.asarray(b)))
    return a == b


def build(cfg: ExploreConfig):
    """(plant, controller, reference, simulate keywords); a bad gain or option
    raises the ValueError of the gains dataclass / controller unchanged."""
    setup = paper.paper_case(cfg.case)
    ctrl = make_controller(cfg.controller, setup.model, cfg.settings())
    q0 = setup.q0 if cfg.q0 is None else np.asarray(cfg.q0, dtype=float)
    if cfg.disturbance_scale == 1.0:
        dist = setup.disturbance
    else:
        dist = ScaledDisturbance(setup.disturbance, cfg.disturbance_scale)
    kw = dict(q0=q0, dq0=setup.dq0, t_final=cfg.t_final, dt=DT, disturbance=dist, seed=cfg.seed,
              noise_q=cfg.noise_q, torque_limit=cfg.torque_limit, control_period=cfg.control_period)
    return setup.plant, ctrl, setup.reference, kw


def run_config(cfg: ExploreConfig):
    """(Result, controller) of one configuration."""
    plant, ctrl, ref, kw = build(cfg)
    return simulate(plant, ctrl, ref, **kw), ctrl


def _fmt(v):
    if isinstance(v, tuple):
        return ",".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return str(v)


def to_command(cfg: ExploreConfig) -> tuple:
    """(command line, notes): the ``fixedtime simulate`` line that runs ``cfg``,
    and a list of settings the command line cannot express (empty when it is exact)."""
    parts = ["fixedtime", "simulate", "--controller", cfg.controller, "--case", str(cfg.case)]
    if cfg.t_final != paper.T_FINAL:
        parts += ["--t-final", _fmt(float(cfg.t_final))]
    for k, v in cfg.changed_settings().items():
        parts += ["--set", f"{k}={_fmt(v)}"]
    if cfg.torque_limit is not None:
        parts += ["--torque-limit", _fmt(float(cfg.torque_limit))]
    if cfg.noise_q:
        parts += ["--noise-q", _fmt(float(cfg.noise_q))]
        if cfg.seed:
            parts += ["--seed", str(cfg.seed)]
    if cfg.control_period is not None:
        parts += ["--control-period", _fmt(float(cfg.control_period))]
    notes = []
    if cfg.q0 is not None:
        notes.append(f"initial state q0 = {list(cfg.q0)} (simulate takes only --case)")
    if cfg.disturbance_scale != 1.0:
        notes.append(f"disturbance scale {cfg.disturbance_scale:g} (simulate applies --disturbance to "
                     "--robot runs only)")
    return shlex.join(parts), notes


def gains_toml(cfg: ExploreConfig) -> str:
    """The text of the gains file ``fixedtime simulate --gains FILE`` reads:
    every gain and option of ``cfg``'s controller, written by
    :func:`fixedtime.controllers.gains_file.write_gains_toml`."""
    from ..controllers.gains_file import write_gains_toml

    make_controller(cfg.controller, None, cfg.settings())  # a bad gain raises here, not in the file
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"gains_{cfg.controller}.toml"
        write_gains_toml(path, cfg.controller, cfg.settings(),
                         comment=f"{cfg.controller} gains from 'fixedtime explore'\n"
                                 f"use: fixedtime simulate --controller {cfg.controller} --gains {path.name}")
        return path.read_text()
