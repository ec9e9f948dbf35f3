"""What the explorer simulates, without any web code.

:class:`ExploreConfig` is one configuration (controller, its options and
gains, the case or initial state, disturbance scale, torque limit, noise,
control period), on the paper's two-link arm or, with a :class:`RobotSpec`,
on a URDF robot set up as ``fixedtime simulate --robot`` sets it up
(:func:`fixedtime.robots.robot_case`). :func:`run_config` builds the controller through
:func:`fixedtime.controllers.factory.make_controller`, so every gain rule is
the gains dataclass's own, and runs the compiled :func:`fixedtime.simulate`.
:func:`to_command` writes the equivalent ``fixedtime simulate`` line and
:func:`gains_toml` the file that ``simulate --gains`` reads.
"""

from __future__ import annotations

import os
import shlex
import tempfile
from dataclasses import dataclass, field, fields, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .. import paper
from ..controllers import registry
from ..controllers.factory import make_controller
from ..disturbances import Disturbance, ScaledDisturbance
from ..references import Reference
from ..robots import ROBOT_DEFAULTS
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


def gain_specs(controller: str, n: int = N_DOF, base: dict | None = None) -> list:
    """The inputs for ``controller`` on an ``n``-joint plant, read from its gains
    dataclass: odd-integer fields (``ODD``) become odd-only sliders; a per-joint
    field whose default depends on the joint (FTNSM a1, a2: the paper's pair for
    n = 2, its first value on every joint otherwise) gets ``n`` inputs; every
    other field one number. ``base`` ({gain: value}) replaces defaults (the
    scaled robust gains of ``--scale-gains``)."""
    key = tuple(sorted((base or {}).items()))
    try:
        return list(_cached_gain_specs(controller, n, key))
    except TypeError:  # a base value that cannot be a cache key (a list): read the dataclass again
        return list(_gain_specs(controller, n, dict(key)))


@lru_cache(maxsize=64)
def _cached_gain_specs(controller: str, n: int, base: tuple) -> tuple:
    """:func:`gain_specs` once per (controller, joints, base gains): the page asks for them several times a run."""
    return _gain_specs(controller, n, dict(base))


def _gain_specs(controller: str, n: int, base: dict) -> tuple:
    gcls = registry.lookup(controller).GAINS
    g0 = gcls()
    odd = set(getattr(gcls, "ODD", ()))
    out = []
    for f in fields(gcls):
        v = base.get(f.name, getattr(g0, f.name))
        if v is None and hasattr(g0, "per_joint"):
            vals = g0.per_joint(f.name, n)
            out += [GainSpec(f"{f.name}[{i}]", f.name, i, float(vals[i]), False) for i in range(n)]
        elif isinstance(v, tuple):
            out += [GainSpec(f"{f.name}[{i}]", f.name, i, float(v[i]), False) for i in range(len(v))]
        else:
            out.append(GainSpec(f.name, f.name, None, float(v), f.name in odd))
    # the adaptive estimates' initial values (h1_hat(0), h2_hat(0)): a controller field, not a
    # gain, but set the same way (``--set h0=h1,h2``) and checked by the controller (>= 0)
    cls = registry.lookup(controller)
    h0 = getattr(cls, "h0", None)
    if isinstance(h0, tuple):
        out += [GainSpec(f"h0[{i}]", "h0", i, float(v), False) for i, v in enumerate(h0)]
    return tuple(out)


def default_options(controller: str) -> dict:
    cls = registry.lookup(controller)
    return {k: v[0] for k, v in cls.OPTIONS.items()}


def default_gains(controller: str, n: int = N_DOF, base: dict | None = None) -> dict:
    """{widget key: value} at the dataclass defaults (``base`` replacing some)."""
    return {s.key: (int(s.default) if s.odd else s.default) for s in gain_specs(controller, n, base)}


@dataclass(frozen=True)
class RobotSpec:
    """A URDF robot and the setup flags of ``fixedtime simulate --robot`` (same names; the
    defaults of both are :data:`fixedtime.robots.ROBOT_DEFAULTS`; the disturbance scale is
    :attr:`ExploreConfig.disturbance_scale`).

    robot: an example-robot-data name (``panda``, ``ur5``, ...) or a URDF path; mass_error:
    the nominal model's link masses and inertias are scaled by ``1 - mass_error``; lock:
    joints to lock (None: the robot's own default); amplitude, omega: the reference
    sinusoid around the home posture; scale_gains: the robust gains scaled by kappa
    (:func:`fixedtime.robots.scaled_gain_settings`) as the page's defaults; inertia: what a
    URDF link whose rotational inertia no body has gets (``--inertia``: ``"check"`` refuses
    the file, ``"balance"`` and ``"from-geometry"`` repair it)."""

    robot: str
    mass_error: float = ROBOT_DEFAULTS.mass_error
    lock: tuple | None = ROBOT_DEFAULTS.locked_joints
    amplitude: float = ROBOT_DEFAULTS.amplitude
    omega: float = ROBOT_DEFAULTS.omega
    scale_gains: bool = False
    inertia: str = "check"

    def __post_init__(self):
        from ..plants.pinocchio import INERTIA_MODES  # the modes' declaration; Pinocchio is not imported

        if self.inertia not in INERTIA_MODES:
            raise ValueError(f"inertia must be one of {', '.join(INERTIA_MODES)}, got {self.inertia!r}")
        if isinstance(self.robot, os.PathLike):
            object.__setattr__(self, "robot", os.fspath(self.robot))
        if not isinstance(self.robot, str) or not self.robot:
            raise ValueError(f"robot must be a robot name or a URDF path, got {self.robot!r}")
        if self.lock is not None:
            lock = (self.lock,) if isinstance(self.lock, str) else tuple(self.lock)
            if not lock or not all(isinstance(j, str) and j for j in lock):
                raise ValueError(f"lock must name the joints to lock (None: the robot's default), got {self.lock!r}")
            object.__setattr__(self, "lock", lock)

    @classmethod
    def from_args(cls, args) -> "RobotSpec | None":
        """The spec of the ``--robot`` flags (``fixedtime simulate``'s robot flags);
        None without ``--robot``."""
        if getattr(args, "robot", None) is None:
            return None
        return cls(robot=args.robot, mass_error=args.mass_error, lock=args.lock, amplitude=args.amplitude,
                   omega=args.omega, scale_gains=bool(args.scale_gains),
                   inertia=getattr(args, "inertia", "check"))

    def flags(self, disturbance_scale: float) -> list:
        """The ``simulate`` flags of this spec (only those that differ from the flags' defaults,
        :data:`fixedtime.robots.ROBOT_DEFAULTS`)."""
        d = ROBOT_DEFAULTS
        parts = ["--robot", self.robot]
        if self.mass_error != d.mass_error:
            parts += ["--mass-error", _fmt(float(self.mass_error))]
        for j in self.lock or ():
            parts += ["--lock", j]
        if self.amplitude != d.amplitude:
            parts += ["--amplitude", _fmt(float(self.amplitude))]
        if self.omega != d.omega:
            parts += ["--omega", _fmt(float(self.omega))]
        if disturbance_scale != d.disturbance_scale:
            parts += ["--disturbance", _fmt(float(disturbance_scale))]
        if self.scale_gains:
            parts += ["--scale-gains"]
        if self.inertia != "check":
            parts += ["--inertia", self.inertia]
        return parts


def _robot_plant(robot, lock, inertia="check"):
    """The URDF robot (its file read once per process while it stays the same:
    :func:`fixedtime.plants.pinocchio.load_urdf_cached`; an edited file is read again)."""
    from ..plants.pinocchio import PinocchioRobot

    try:
        return PinocchioRobot(robot, locked_joints=None if lock is None else list(lock), inertia=inertia)
    except ImportError as exc:  # the robots extra is missing: a one-line error, as for any bad input
        raise ValueError(str(exc)) from None


def robot_setup(spec: RobotSpec, disturbance_scale: float = ROBOT_DEFAULTS.disturbance_scale):
    """(setup, kappa): :func:`fixedtime.robots.robot_case` for ``spec``, as ``simulate --robot``
    builds it, and the robust-gain scale kappa (:func:`fixedtime.robots.robust_gain_scale`;
    None unless ``spec.scale_gains``). Built on every call (a few milliseconds); the URDF file
    itself is read once per process while it stays the same."""
    from ..robots import robot_case, robust_gain_scale

    plant = _robot_plant(spec.robot, spec.lock, spec.inertia)
    setup = robot_case(plant, mass_error=spec.mass_error, amplitude=spec.amplitude, omega=spec.omega,
                       disturbance_scale=disturbance_scale)
    kappa = robust_gain_scale(setup.plant, setup.model, setup.disturbance) if spec.scale_gains else None
    return setup, kappa


@dataclass(frozen=True)
class ExploreConfig:
    controller: str = "ftnsm"
    options: dict = field(default_factory=dict)   # option -> value; missing = default
    gains: dict = field(default_factory=dict)     # widget key -> value; missing = default
    case: int = 1
    q0: tuple | None = None                       # overrides ``case``
    disturbance_scale: float = ROBOT_DEFAULTS.disturbance_scale  # (26) x this; on a robot, robot_case's scale
    torque_limit: float | None = None             # N m, every joint; None = unlimited
    noise_q: float = 0.0                          # std of noise on measured q [rad]
    control_period: float | None = None           # s; None = continuous
    t_final: float = paper.T_FINAL
    seed: int = 0
    robot: RobotSpec | None = None                # None: the paper's arm (``case``); else a URDF robot

    def with_(self, **kw) -> "ExploreConfig":
        return replace(self, **kw)

    def robot_setup(self):
        """(setup, kappa) of the robot (:func:`robot_setup`); only for a robot configuration."""
        return robot_setup(self.robot, float(self.disturbance_scale))

    @property
    def n_dof(self) -> int:
        return N_DOF if self.robot is None else self.robot_setup()[0].plant.n_dof

    def base_gains(self) -> dict:
        """Gains that replace the dataclass defaults: the scaled robust gains of a robot with
        ``scale_gains`` (as ``simulate --robot --scale-gains`` sets them), else none."""
        if self.robot is None or not self.robot.scale_gains:
            return {}
        from ..robots import scaled_gain_settings

        return scaled_gain_settings(self.controller, self.robot_setup()[1])

    def gain_specs(self) -> list:
        return gain_specs(self.controller, self.n_dof, self.base_gains())

    def default_gains(self) -> dict:
        return default_gains(self.controller, self.n_dof, self.base_gains())

    def gain_values(self) -> dict:
        """{gain field: value} for make_controller: per-joint inputs joined into tuples. A key
        that is not one of the controller's inputs (``a1`` where the inputs are ``a1[0]``,
        ``a1[1]``) is refused by name, not left out."""
        specs = self.gain_specs()
        known = [s.key for s in specs]
        unknown = [k for k in self.gains if k not in known]
        if unknown:
            raise ValueError(f"{self.controller} has no gain input {unknown[0]!r}; its inputs are "
                             + ", ".join(known))
        vals = {**self.default_gains(), **self.gains}
        out = {}
        for s in specs:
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
        """Only the settings that differ from the controller's defaults (for the command line;
        for a robot with ``scale_gains``, from the scaled defaults that ``--scale-gains`` sets)."""
        base = {**default_options(self.controller), **self.with_(gains={}).gain_values()}
        return {k: v for k, v in self.settings().items() if not _same(v, base.get(k))}


def _same(a, b):
    if isinstance(a, tuple) or isinstance(b, tuple):
        return np.shape(a) == np.shape(b) and bool(np.all(np.asarray(a) == np.asarray(b)))
    return a == b


def build(cfg: ExploreConfig):
    """(plant, controller, reference, simulate keywords); a bad gain or option
    raises the ValueError of the gains dataclass / controller unchanged.

    On the paper's arm the disturbance scale multiplies (26); on a robot it is the
    ``--disturbance`` scale of :func:`fixedtime.robots.robot_case` (0 = none)."""
    if cfg.robot is None:
        setup = paper.paper_case(cfg.case)
    else:
        setup = cfg.robot_setup()[0]
    ctrl = make_controller(cfg.controller, setup.model, cfg.settings())
    q0 = setup.q0 if cfg.q0 is None else np.asarray(cfg.q0, dtype=float)
    if cfg.robot is not None or cfg.disturbance_scale == 1.0:
        dist = setup.disturbance
    else:
        dist = ScaledDisturbance(setup.disturbance, cfg.disturbance_scale)
    kw = dict(q0=q0, dq0=setup.dq0, t_final=cfg.t_final, dt=DT, disturbance=dist, seed=cfg.seed,
              noise_q=cfg.noise_q, torque_limit=cfg.torque_limit, control_period=cfg.control_period)
    return setup.plant, ctrl, setup.reference, kw


def run_config(cfg: ExploreConfig):
    """(Result, controller) of one configuration. The reference and the disturbance on the
    time grid are evaluated once per scenario and reused by the runs after (each run gets
    its own copy): only the gains or options change between most runs of the page."""
    plant, ctrl, ref, kw = build(cfg)
    kw["disturbance"] = _memo(kw["disturbance"], _GridMemoDisturbance)
    return simulate(plant, ctrl, _memo(ref, _GridMemoReference), **kw), ctrl


class _GridMemo:
    """``evaluate`` of ``inner`` (a reference or a disturbance, both functions of time only),
    kept for the last time grid it was asked about."""

    def __init__(self, inner):
        self.inner = inner
        self._grid = None
        self._values = None

    @property
    def n_dof(self):
        return self.inner.n_dof

    def evaluate(self, t):
        t = np.asarray(t)
        g = self._grid
        if g is None or g.shape != t.shape or not np.array_equal(g, t):
            self._values = self.inner.evaluate(t)
            self._grid = np.array(t, copy=True)
        v = self._values
        return tuple(np.array(a, copy=True) for a in v) if isinstance(v, tuple) else np.array(v, copy=True)

    def __repr__(self):  # the run's settings name the term itself
        return repr(self.inner)


class _GridMemoReference(_GridMemo, Reference):
    pass


class _GridMemoDisturbance(_GridMemo, Disturbance):
    pass


_MEMOS: dict = {}


def _memo(term, cls):
    """The memo of ``term``: one per equal term (a hashable one, with the same repr) or per
    object; the last 8 are kept."""
    try:
        key = (cls, term, repr(term))
        hash(key)
    except TypeError:
        key = (cls, id(term))  # the memo holds the term, so its id is not reused
    m = _MEMOS.get(key)
    if m is None:
        m = _MEMOS[key] = cls(term)
        while len(_MEMOS) > 8:
            _MEMOS.pop(next(iter(_MEMOS)))
    return m


def _fmt(v):
    if isinstance(v, tuple):
        return ",".join(_fmt(x) for x in v)
    if isinstance(v, float):
        return repr(v)  # round-trips exactly
    return str(v)


def to_command(cfg: ExploreConfig) -> tuple:
    """(command line, notes): the ``fixedtime simulate`` line that runs ``cfg``,
    and a list of settings the command line cannot express (empty when it is exact)."""
    parts = ["fixedtime", "simulate", "--controller", cfg.controller]
    if cfg.robot is None:
        parts += ["--case", str(cfg.case)]
    else:
        parts += cfg.robot.flags(cfg.disturbance_scale)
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
        notes.append(f"initial state q0 = {list(cfg.q0)} "
                     + ("(simulate takes only --case)" if cfg.robot is None
                        else "(simulate --robot starts at the home posture)"))
    if cfg.robot is None and cfg.disturbance_scale != 1.0:
        notes.append(f"disturbance scale {cfg.disturbance_scale:g} (simulate applies --disturbance to "
                     "--robot runs only)")
    return shlex.join(parts), notes


def gains_toml(cfg: ExploreConfig) -> str:
    """The text of the gains file ``fixedtime simulate --gains FILE`` reads:
    every gain and option of ``cfg``'s controller, written by
    :func:`fixedtime.controllers.gains_file.write_gains_toml`."""
    from ..controllers.gains_file import write_gains_toml

    model = None if cfg.robot is None else cfg.robot_setup()[0].model  # the robot's n joints
    make_controller(cfg.controller, model, cfg.settings())  # a bad gain raises here, not in the file
    robot = "" if cfg.robot is None else " " + shlex.join(["--robot", cfg.robot.robot])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"gains_{cfg.controller}.toml"
        write_gains_toml(path, cfg.controller, cfg.settings(),
                         comment=f"{cfg.controller} gains from 'fixedtime explore'\n"
                                 f"use: fixedtime simulate --controller {cfg.controller}{robot} --gains {path.name}")
        return path.read_text()
