"""Argument helpers shared by several commands (no command imports another).

The robustness flags of ``fixedtime simulate`` (actuator, sensor, sampling and
model-error options) are declared and parsed here.
"""

from __future__ import annotations

import math


def _numbers(flag, text, *, positive=False, nonnegative=False, allow_inf=False):
    """'5' -> 5.0, '5,3' -> [5.0, 3.0]; a bad entry is an error naming the flag and the range."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{flag} expects a number or comma-separated numbers (one per joint), got {text!r}") \
            from None
    rule = "> 0" if positive else (">= 0" if nonnegative else "finite")
    for v in vals:
        if math.isnan(v) or (math.isinf(v) and not (allow_inf and v > 0)) \
                or (positive and not v > 0) or (nonnegative and not v >= 0):
            raise ValueError(f"{flag} values must be {rule}"
                             + (" (inf = no limit)" if allow_inf else "") + f", got {text!r}")
    return vals[0] if len(vals) == 1 else vals


def add_simulation_options(p):
    """Add the actuator / sensor / sampling / model-error flags to a parser."""
    g = p.add_argument_group("robustness (docs/robustness.md)")
    g.add_argument("--torque-limit", metavar="L[,L2,...]", default=None,
                   help="actuator limit |tau_i| <= L_i [N m] applied to what reaches the plant (default: none)")
    g.add_argument("--anti-windup", choices=("none", "freeze"), default="none",
                   help="none: the controller never sees the saturation; freeze: its adaptive state stops "
                        "while any joint saturates")
    g.add_argument("--noise-q", metavar="STD[,STD2]", default="0",
                   help="std of Gaussian noise on the measured q, per joint [rad]")
    g.add_argument("--noise-dq", metavar="STD[,STD2]", default="0",
                   help="std of Gaussian noise on the measured dq, per joint [rad/s]")
    g.add_argument("--quantization", metavar="RES", default="0",
                   help="encoder resolution of the measured q [rad] (0: none)")
    g.add_argument("--seed", type=int, default=0, help="seed of the measurement-noise generator")
    g.add_argument("--control-period", metavar="T", default=None,
                   help="sampled-data control period [s], a whole multiple of --dt (implies zero-order hold)")
    g.add_argument("--delay", action="store_true", help="apply each command one control period late")
    g.add_argument("--scale", action="append", metavar="NAME=FACTOR", default=[],
                   help="true-plant parameter NAME = FACTOR x the nominal model's NAME "
                        "(m1, m2, l1, l2, J1, J2, g; repeatable; paper arm only)")
    return g


def simulation_options(args) -> dict:
    """The simulate() keywords of the flags added by :func:`add_simulation_options`."""
    opts = {"anti_windup": args.anti_windup, "delay": bool(args.delay)}
    if args.torque_limit is not None:
        opts["torque_limit"] = _numbers("--torque-limit", args.torque_limit, positive=True, allow_inf=True)
    opts["noise_q"] = _numbers("--noise-q", args.noise_q, nonnegative=True)
    opts["noise_dq"] = _numbers("--noise-dq", args.noise_dq, nonnegative=True)
    q = _numbers("--quantization", args.quantization, nonnegative=True)
    if isinstance(q, list):
        raise ValueError(f"--quantization takes one resolution for every joint, got {args.quantization!r}")
    opts["quantization"] = q
    if args.seed < 0:
        raise ValueError(f"--seed must be a non-negative integer, got {args.seed}")
    opts["seed"] = args.seed
    if args.control_period is not None:
        cp = _numbers("--control-period", args.control_period, positive=True)
        if isinstance(cp, list):
            raise ValueError(f"--control-period takes one period, got {args.control_period!r}")
        n = round(cp / args.dt)
        if n < 1 or abs(n * args.dt - cp) > 1e-9 * cp:
            raise ValueError(f"--control-period ({cp:g} s) must be a positive whole multiple of --dt "
                             f"({args.dt:g} s), e.g. {max(n, 1) * args.dt:g}")
        opts["control_period"] = cp
    if args.delay and args.control_period is None and args.hold != "zoh":
        raise ValueError("--delay needs sampled control: give --control-period (or --hold zoh)")
    return opts


def parse_scale(items) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ValueError(f"--scale expects NAME=FACTOR (e.g. m2=1.5), got {item!r}")
        k, v = (s.strip() for s in item.split("=", 1))
        f = _numbers(f"--scale {k}", v, positive=True)
        if isinstance(f, list):
            raise ValueError(f"--scale {k} takes one factor, got {v!r}")
        out[k] = f
    return out


def scaled_true_plant(plant, model, items):
    """``plant`` with each named parameter set to FACTOR x ``model``'s value."""
    factors = parse_scale(items)
    if not factors:
        return plant
    from dataclasses import fields, replace

    from ..plants import TwoLinkArm

    if not isinstance(plant, TwoLinkArm) or not isinstance(model, TwoLinkArm):
        raise ValueError("--scale applies to the paper's two-link arm only (not to --robot plants)")
    allowed = [f.name for f in fields(model.params)]
    bad = sorted(set(factors) - set(allowed))
    if bad:
        raise ValueError(f"--scale: unknown parameter(s) {bad}; allowed: {', '.join(allowed)}")
    return TwoLinkArm(replace(plant.params, **{k: getattr(model.params, k) * f for k, f in factors.items()}))


def reject_with_scenario(args):
    """The robustness flags are per-run settings; with --scenario they belong in the file."""
    if not getattr(args, "scenario", None):
        return
    given = [flag for flag, val, default in (
        ("--torque-limit", args.torque_limit, None), ("--anti-windup", args.anti_windup, "none"),
        ("--noise-q", args.noise_q, "0"), ("--noise-dq", args.noise_dq, "0"),
        ("--quantization", args.quantization, "0"), ("--seed", args.seed, 0),
        ("--control-period", args.control_period, None), ("--delay", args.delay, False),
        ("--scale", args.scale, [])) if val != default]
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --scenario: put the settings in the "
                         "scenario file")
