"""The run options of a closed-loop simulation, declared and checked once.

:class:`RunOptions` holds everything about *how* a closed loop is run, as
opposed to *what* is run (plant, controller, reference, disturbance, initial
state): the time grid, how the controller is sampled, the actuator limit, the
measurement imperfections and the divergence bound.

``simulate``, ``simulate_batch``, :class:`~fixedtime.realtime.RealTimeController`,
the scenario files and the command line all read their options through it, so
each option has one name, one default and one rule. The simulators accept the
fields as keywords too (``simulate(..., dt=1e-3, torque_limit=40)``) or as
``options=RunOptions(...)``; :func:`resolve` combines the two.

The options hold no joint count: a per-joint option (``torque_limit``,
``noise_q``, ``noise_dq``) is a number for every joint or a tuple with one
entry per joint, and its length is checked against the plant when the run is
prepared.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace

import numpy as np

from ._validate import choice, finite_float, integer, whole_steps

__all__ = ["RunOptions", "HOLDS", "ANTI_WINDUP", "resolve", "option_names"]

#: ``hold``: "stage" evaluates the controller at every RK4 stage (continuous-time
#: control); "zoh" computes the torque once per control period and holds it.
HOLDS = ("stage", "zoh")
#: ``anti_windup``: "freeze" stops the adaptation while any joint saturates.
ANTI_WINDUP = ("none", "freeze")

# the kind of each field, as the scenario files and the CLI read it
NUMBER, INTEGER, BOOL, CHOICE, PER_JOINT = "number", "integer", "bool", "choice", "per-joint"


def _opt(default, kind, doc, choices=None):
    return field(default=default, metadata={"kind": kind, "doc": doc, "choices": choices})


def _per_joint(name, value, *, positive=False, allow_inf=False):
    """A number or a sequence of numbers -> float or tuple of floats (checked)."""
    seq = isinstance(value, (list, tuple, np.ndarray)) and np.ndim(value) > 0
    if not seq and (isinstance(value, (bool, np.bool_))
                    or not isinstance(value, (int, float, np.integer, np.floating, np.ndarray))):
        raise TypeError(f"{name} must be a number or a sequence of numbers (one per joint), "
                        f"got {value!r} ({type(value).__name__})")
    try:
        vals = np.atleast_1d(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number or a sequence of numbers (one per joint), "
                        f"got {value!r}") from None
    if vals.ndim != 1 or vals.size == 0:
        raise ValueError(f"{name} must be a number or a flat sequence with one entry per joint, "
                         f"got shape {vals.shape}")
    bad = np.isnan(vals) if allow_inf else ~np.isfinite(vals)
    if bad.any():
        raise ValueError(f"{name} must be finite, got {vals.tolist()}")
    if positive and not (vals > 0).all():
        raise ValueError(f"{name} must be > 0 for every joint, got {vals.tolist()}")
    if not positive and not (vals >= 0).all():
        raise ValueError(f"{name} must be >= 0 for every joint, got {vals.tolist()}")
    return tuple(float(v) for v in vals) if seq else float(vals[0])


@dataclass(frozen=True)
class RunOptions:
    """How a closed loop is run (every field has a default; all are checked here).

    t_final : horizon [s]; ``None`` leaves it to the caller (``simulate``
        needs one, a :class:`~fixedtime.realtime.RealTimeController` has none).
        It must be a whole number of steps ``dt``.
    dt : fixed RK4 step [s] (> 0).
    t0 : start time [s]; the grid is t_k = t0 + k dt.
    hold : "stage" (controller evaluated at every RK4 stage) or "zoh"
        (torque computed once per control period and held).
    control_period : sampled-data control period [s], a whole multiple of dt;
        ``None`` = every step. Giving one implies "zoh".
    delay : apply each command one control period late (needs "zoh" or a
        control period).
    torque_limit : actuator limit |tau_i| <= limit_i [N m], a number or one per
        joint (inf = no limit); ``None`` = no limit.
    anti_windup : "none" or "freeze" (no adaptation while any joint saturates; needs
        ``torque_limit``, a ValueError otherwise).
    noise_q, noise_dq : standard deviations of Gaussian noise on the measured q
        [rad] and dq [rad/s], a number or one per joint (>= 0).
    quantization : encoder resolution of the measured q [rad] (0 = none).
    seed : seed of the counter-based noise generator, in [0, 2**62).
    bound : a run whose |q| or |dq| exceeds this stops with status "diverged".
    """

    t_final: float | None = _opt(None, NUMBER, "horizon [s]")
    dt: float = _opt(1e-3, NUMBER, "fixed RK4 step [s]")
    t0: float = _opt(0.0, NUMBER, "start time [s]")
    hold: str = _opt("stage", CHOICE, "controller hold", HOLDS)
    control_period: float | None = _opt(None, NUMBER, "sampled-data control period [s]")
    delay: bool = _opt(False, BOOL, "apply each command one control period late")
    torque_limit: float | tuple | None = _opt(None, PER_JOINT, "actuator limit per joint [N m]")
    anti_windup: str = _opt("none", CHOICE, "anti-windup of the adaptation (freeze needs torque_limit)",
                            ANTI_WINDUP)
    noise_q: float | tuple = _opt(0.0, PER_JOINT, "std of the noise on q per joint [rad]")
    noise_dq: float | tuple = _opt(0.0, PER_JOINT, "std of the noise on dq per joint [rad/s]")
    quantization: float = _opt(0.0, NUMBER, "encoder resolution of q [rad]")
    seed: int = _opt(0, INTEGER, "seed of the noise generator")
    bound: float = _opt(1e4, NUMBER, "divergence bound on |q| and |dq|")

    def __post_init__(self):
        put = lambda name, v: object.__setattr__(self, name, v)  # noqa: E731 (frozen dataclass)
        dt = finite_float("dt", self.dt, positive=True)
        put("dt", dt)
        put("t0", finite_float("t0", self.t0))
        if self.t_final is not None:
            t_final = finite_float("t_final", self.t_final)
            if not t_final >= dt:
                raise ValueError(f"t_final must be >= dt ({dt!r}), got {t_final!r}")
            n_steps = whole_steps("t_final", t_final, "dt", dt)
            if abs(n_steps * dt - t_final) > 1e-9 * max(1.0, t_final):
                raise ValueError(f"t_final ({t_final!r}) must be a whole number of steps dt ({dt!r})")
            put("t_final", t_final)
        put("hold", choice("hold", self.hold, HOLDS))
        if self.control_period is not None:
            cp = finite_float("control_period", self.control_period, positive=True)
            every = whole_steps("control_period", cp, "dt", dt)
            if every < 1 or abs(every * dt - cp) > 1e-9 * cp:
                raise ValueError(f"control_period ({cp!r}) must be a positive whole multiple of dt ({dt!r}), "
                                 f"e.g. {max(every, 1) * dt:g}")
            put("control_period", cp)
        if not isinstance(self.delay, (bool, np.bool_)) and self.delay not in (0, 1):
            raise ValueError(f"delay must be True/False (a one-period delay), got {self.delay!r}")
        put("delay", bool(self.delay))
        if self.delay and self.sampled_hold == "stage":
            raise ValueError("delay needs a sampled controller: use hold 'zoh' or a control_period")
        if self.torque_limit is not None:
            put("torque_limit", _per_joint("torque_limit", self.torque_limit, positive=True, allow_inf=True))
        put("anti_windup", choice("anti_windup", self.anti_windup, ANTI_WINDUP))
        if self.anti_windup == "freeze" and self.torque_limit is None:
            # freeze acts only while a joint saturates: without a limit it would silently do nothing
            raise ValueError("anti_windup='freeze' needs a torque_limit (it stops the adaptation while a joint "
                             "saturates); give torque_limit, or torque_limit=inf to run it explicitly unlimited")
        put("noise_q", _per_joint("noise_q", self.noise_q))
        put("noise_dq", _per_joint("noise_dq", self.noise_dq))
        put("quantization", finite_float("quantization", self.quantization, nonnegative=True))
        s = self.seed
        put("seed", integer("seed", s))
        put("bound", finite_float("bound", self.bound, positive=True))

    # ---- derived values -------------------------------------------------------------
    @property
    def sampled_hold(self) -> str:
        """The hold actually used: a control period makes "stage" a "zoh"."""
        return "zoh" if self.control_period is not None else self.hold

    @property
    def steps_per_control(self) -> int:
        """Integration steps per control period (1 without a control period)."""
        return 1 if self.control_period is None else int(round(self.control_period / self.dt))

    @property
    def n_steps(self) -> int:
        """Number of steps of the horizon (needs ``t_final``)."""
        if self.t_final is None:
            raise ValueError("t_final is not set: give the horizon [s]")
        return int(round(self.t_final / self.dt))

    def replace(self, **changes) -> "RunOptions":
        """A copy with some fields changed (checked again)."""
        unknown = sorted(set(changes) - set(option_names()))
        if unknown:
            raise TypeError(f"unknown run option(s) {unknown}; allowed: {', '.join(option_names())}")
        return replace(self, **changes)

    def non_default(self) -> dict:
        """{field: value} of the fields that differ from their defaults."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if not _same(getattr(self, f.name), _default(f))}


def option_names() -> tuple:
    """The field names of :class:`RunOptions`, in declaration order."""
    return tuple(f.name for f in fields(RunOptions))


def _default(f):
    return f.default if f.default is not MISSING else f.default_factory()


def _same(a, b):
    try:
        return bool(np.all(np.asarray(a, dtype=object) == np.asarray(b, dtype=object))) and \
            np.shape(a) == np.shape(b)
    except (TypeError, ValueError):
        return a == b


def _plain(v):
    if isinstance(v, np.ndarray):
        return tuple(v.tolist()) if v.ndim else v.item()
    if isinstance(v, list):
        return tuple(v)
    return v


def resolve(options=None, keywords=None, *, caller="simulate") -> RunOptions:
    """Combine ``options=`` and run-option keywords into one :class:`RunOptions`.

    A keyword fills a field; with ``options`` given, a keyword may only name a
    field that ``options`` leaves at its default (giving one field both ways is
    a ``TypeError`` naming it). Unknown keywords are a ``TypeError`` as Python's
    own."""
    keywords = dict(keywords or {})
    names = option_names()
    unknown = [k for k in keywords if k not in names]
    if unknown:
        raise TypeError(f"{caller}() got an unexpected keyword argument {unknown[0]!r} "
                        f"(run options: {', '.join(names)})")
    keywords = {k: _plain(v) for k, v in keywords.items()}
    if options is None:
        return RunOptions(**keywords)
    if not isinstance(options, RunOptions):
        raise TypeError(f"options must be a fixedtime RunOptions, got {type(options).__name__}")
    if not keywords:
        return options
    both = sorted(set(keywords) & set(options.non_default()))
    if both:
        raise TypeError(f"{caller}(): {', '.join(both)} given both as a keyword and in options=; "
                        "give each run option once")
    return replace(options, **keywords)
