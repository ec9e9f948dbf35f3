"""``fixedtime simulate``: one closed-loop run of the paper's setup."""

from __future__ import annotations

import argparse

from .. import paper
from .._io import check_output, ensure_writable_dir
from ..controllers.factory import controller_names, make_controller
from ..simulate import simulate
from ._run_options import (add_robot_arguments, add_run_option_arguments, add_scale_argument,
                           refuse_paper_only_flags, refuse_robot_only_flags, robot_flags,
                           given_run_option_flags, parse_sets, run_options_from_args, scaled_true_plant, to_flags)
from . import input_path

#: the formats --out writes, chosen by the file's suffix
OUT_SUFFIXES = {".npz": "arrays and metadata, read by Result.load",
                ".csv": "one row per sample: t,q1,...,tau1,..."}


def register(sub):
    p = sub.add_parser(
        "simulate", help="simulate one closed loop and write a .npz result",
        description="Simulate the paper's two-link arm (true plant, disturbance (26), reference (27)) "
                    "under a controller from the initial state of Table 1 case N, and write the result "
                    "(.npz with t, q, dq, q_ref, dq_ref, tau, controller_state, metadata).",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--controller", choices=controller_names(), default="ftnsm",
                   help="ctc: computed torque; ftnsm: the paper's adaptive FTNSM (19)-(24); anftsmc: (28)-(30)")
    p.add_argument("--case", type=int, choices=sorted(paper.CASES), default=1, help="Table 1 initial state")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                   help="controller option or gain, e.g. j_coeff=printed, Gamma=0.02, a1=1.6,1.7 (repeatable)")
    p.add_argument("--gains", type=input_path, default=None, metavar="FILE",
                   help="gains TOML (e.g. best_gains_ftnsm.toml from 'fixedtime tune'); --set overrides it")
    p.add_argument("--out", type=str, default=None,
                   help="result file: .npz (arrays and metadata) or .csv (one row per sample, columns "
                        "t,q1,...,tau1,...); omit to only print the summary")
    add_robot_arguments(p)
    p.add_argument("--scenario", default=None, metavar="FILE",
                   help="run every run of a scenario TOML file (or a bundled name: section_4_1, section_4_2, "
                        "printed_readings) instead of --controller/--case/--set; --out is then a folder "
                        "that receives <id>.npz per run")
    add_run_option_arguments(p, t_final=paper.T_FINAL, dt=paper.DT)
    m = p.add_argument_group("model error (paper arm)")
    add_scale_argument(m)
    p.set_defaults(func=run)
    return p


def run_scenario(args):
    from ..scenarios import load_scenario

    if args.set:
        raise ValueError("--set cannot be combined with --scenario: put the settings in the scenario file")
    scen = load_scenario(args.scenario)
    if args.out is not None:
        ensure_writable_dir(args.out)
    ok = True
    for spec in scen.runs:
        res = spec.run()
        dest = None
        if args.out is not None:
            dest = res.save(args.out / f"{spec.id}.npz")
        ok = ok and res.ok
        print(f"{scen.name}/{spec.id} ({spec.label}): {res.summary()}" + (f" -> {dest}" if dest else ""))
    return 0 if ok else 1


def reject_with_scenario(args):
    """The run options are per-run settings; with --scenario they belong in the file."""
    if getattr(args, "scenario", None) is None:
        return
    given = (given_run_option_flags(args) + (["--scale"] if args.scale else [])
             + (["--robot"] if getattr(args, "robot", None) is not None else []))
    if given:
        raise ValueError(f"{', '.join(given)} cannot be combined with --scenario: put the settings in the "
                         "scenario file")


def run(args):
    if args.out is not None:  # before any work: a folder with --scenario, else a file
        if getattr(args, "scenario", None) is not None:
            args.out = check_output(args.out, kind="dir", flag="--out")
        else:
            args.out = check_output(args.out, kind="file", flag="--out", suffixes=OUT_SUFFIXES)
    reject_with_scenario(args)
    refuse_robot_only_flags(args)
    refuse_paper_only_flags(args)
    if getattr(args, "scenario", None) is not None:
        return run_scenario(args)
    options = run_options_from_args(args)
    sets = parse_sets(args.set, args.controller)
    if getattr(args, "gains", None) is not None:
        from ..controllers.gains_file import read_gains_toml

        try:
            gains = read_gains_toml(args.gains, args.controller)[1]
        except UnicodeDecodeError as exc:
            raise ValueError(f"--gains {str(args.gains)!r}: not UTF-8 text (byte {exc.start}); a gains file is "
                             "UTF-8 TOML") from None
        except IsADirectoryError:
            raise ValueError(f"--gains {str(args.gains)!r}: is a folder, not a gains file") from None
        except ValueError as exc:
            hint = "; pass --controller with it" if "gains, not" in str(exc) else ""
            raise ValueError(f"--gains: {exc}{hint}") from None
        sets = {**gains, **sets}
    if args.robot is not None:
        from ..robots import robot_case, robust_gain_scale, scaled_gain_settings

        try:
            setup = robot_case(args.robot, mass_error=args.mass_error, amplitude=args.amplitude, omega=args.omega,
                               disturbance_scale=args.disturbance, locked_joints=args.lock,
                               inertia=args.inertia)
        except ValueError as exc:
            raise ValueError(robot_flags(str(exc))) from None
        if args.scale_gains:
            kappa = robust_gain_scale(setup.plant, setup.model, setup.disturbance)
            sets = {**scaled_gain_settings(args.controller, kappa), **sets}
            print(f"robust gains scaled by kappa = {kappa:.3g}")
        label = f"{args.robot} ({setup.plant.n_dof} joints, mass error {args.mass_error:g})"
    else:
        setup = paper.paper_case(args.case)
        label = f"case {args.case}"
    ctrl = make_controller(args.controller, setup.model, sets)
    plant = scaled_true_plant(setup.plant, setup.model, args.scale)
    try:
        res = simulate(plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0, disturbance=setup.disturbance,
                       options=options)
    except ValueError as exc:  # e.g. a per-joint option of the wrong length for this robot
        raise ValueError(to_flags(str(exc))) from None
    if args.out is not None:
        if args.out.suffix.lower() == ".csv":
            from ..interop import write_csv

            write_csv(res, args.out)
        else:
            res.save(args.out)
    print(f"{args.controller} {label}: {res.summary()}" + (f" -> {args.out}" if args.out else ""))
    return 0 if res.ok else 1
