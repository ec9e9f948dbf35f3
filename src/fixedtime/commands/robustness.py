"""``fixedtime robustness``: sweeps of saturation, noise, sampling and model error."""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from .._io import check_output
from .._validate import integer
from ..studies import robustness as R
from . import add_format_flag, formats_from_args
from ._executor import add_executor_arguments, executor_from_args
from ._run_options import add_inertia_argument, refuse_inertia_without_robot


def register(sub):
    p = sub.add_parser(
        "robustness", help="sweep torque limit, noise, control period and model error; write figures + ROBUSTNESS.md",
        description="On the paper's case 1, sweep one factor at a time (torque limit with and without "
                    "anti-windup, measurement noise on q and dq, encoder quantisation, control period with "
                    "and without a one-period delay, true-plant parameter scaling) for CTC, ANFTSMC, FTNSM "
                    "and FTNSM with j_coeff=printed; write one figure per factor (RMS error, peak torque, "
                    "chattering), rows.csv and a Markdown summary ROBUSTNESS.md.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", type=str, default="robustness", help="output folder")
    add_format_flag(p)
    p.add_argument("--quick", action="store_true",
                   help="a smoke test, not a result: a 3 s horizon and few levels (113 runs)")
    p.add_argument("--factor", action="append", choices=tuple(R.FACTORS), default=None,
                   help="run only this factor (repeatable); default: all")
    p.add_argument("--robot", default=None, metavar="NAME",
                   help="sweep a URDF robot (example-robot-data name such as panda, ur5, or a URDF path) "
                        "instead of the paper's arm; robust gains scaled by kappa")
    add_inertia_argument(p)
    p.add_argument("--seeds", type=int, default=None, help="noise seeds per level (default 3, quick 2)")
    add_executor_arguments(p)
    p.set_defaults(func=run)
    return p


def _say(msg):
    print(f"[robustness] {msg}", flush=True)


def run(args):
    out = check_output(args.out, kind="dir", flag="--out")  # fail before computing anything
    formats = formats_from_args(args)
    cfg = R.SweepConfig.quick() if args.quick else R.SweepConfig()
    changes = {}
    if args.factor:
        changes["factors"] = tuple(dict.fromkeys(args.factor))
    if args.seeds is not None:
        integer("--seeds", args.seeds, minimum=1)
        changes["seeds"] = args.seeds
    refuse_inertia_without_robot(args)
    if getattr(args, "robot", None) is not None:
        changes["robot"] = args.robot
        changes["inertia"] = args.inertia
    if changes:
        cfg = replace(cfg, **changes)
    if cfg.robot is not None:  # the robot file read (and refused if wrong) before the first line and the pool
        from ..plants.pinocchio import PinocchioRobot

        PinocchioRobot(cfg.robot, inertia=cfg.inertia)  # and kept: the sweeps here do not read it again
    t0 = time.perf_counter()
    with executor_from_args(args) as ex:  # its flags checked before the first line is printed
        _say(f"writing to {out}; horizon {cfg.t_final:g} s, factors: {', '.join(cfg.factors)}")
        data = R.run(cfg, executor=ex, progress=lambda m: _say(f"{time.perf_counter() - t0:6.1f} s  {m}"))
    cmd = "fixedtime robustness" + (" --quick" if args.quick else "") \
        + "".join(f" --factor {f}" for f in (args.factor or [])) \
        + (f" --seeds {args.seeds}" if args.seeds is not None else "") \
        + (f" --robot {args.robot}" if getattr(args, "robot", None) is not None else "") \
        + (f" --inertia {args.inertia}" if getattr(args, "inertia", "check") != "check" else "")
    R.write(data, out, command=cmd, progress=_say, formats=formats)
    _say(f"done in {time.perf_counter() - t0:.1f} s: {len(data.rows)} runs -> {out / 'ROBUSTNESS.md'}")
    return 0
