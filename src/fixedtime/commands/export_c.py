"""``fixedtime export-c``: a controller's gains and options as dependency-free C99."""

from __future__ import annotations

import argparse

from ..controllers.registry import exportable_names
from . import input_path


def register(sub):
    p = sub.add_parser(
        "export-c", help="write a controller as C99 sources (ft.h), a gains header, Makefile, CMakeLists.txt "
                         "and the paper's closed loop as a standalone example",
        description="Write the fixedtime C library (one step function per controller, only <math.h>), "
                    "ft_export.h with the chosen gains and options as const initialisers, a Makefile, a "
                    "CMakeLists.txt, example.c (the paper's case 1 for 30 s under disturbance (26), the "
                    "two-link arm in C, RK4 at 1 ms with the torque held per tick, CSV "
                    "t,q1,q2,dq1,dq2,tau1,tau2) and ft_bench.c (a timing loop) into DIR. "
                    "'make' in DIR builds ./example; compare its CSV with "
                    "'fixedtime simulate --hold zoh'.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--controller", choices=exportable_names(), default="ftnsm",
                   help="ctc: computed torque; ftnsm: the paper's adaptive FTNSM (19)-(24); anftsmc: (28)-(30)")
    p.add_argument("--gains", type=input_path, default=None, metavar="FILE",
                   help="gains TOML (e.g. best_gains_ftnsm.toml from 'fixedtime tune'); --set overrides it")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", default=[],
                   help="controller option or gain, e.g. j_coeff=printed, Gamma=0.02, a1=1.6,1.7 (repeatable)")
    p.add_argument("--torque-limit", metavar="L[,L2]", default=None,
                   help="actuator limit |tau_i| <= L_i [N m] written into ft_export_loop (default: none; "
                        "inf = no limit); compare with 'fixedtime simulate --hold zoh --torque-limit'")
    p.add_argument("--anti-windup", choices=("none", "freeze"), default="none",
                   help="freeze: the adaptive state stops while any joint saturates (ft_export_loop)")
    p.add_argument("--out", type=str, required=True, metavar="DIR",
                   help="output folder (created if needed; files of the same names are replaced)")
    p.set_defaults(func=run)
    return p


def run(args):
    from ..controllers.factory import make_controller
    from ..export_c import export_c
    from ..plants import TwoLinkArm
    from ._run_options import parse_sets

    from .._io import check_output

    args.out = check_output(args.out, kind="dir", flag="--out")
    sets = parse_sets(args.set, args.controller)  # its message names --set
    file_gains = {}
    source = ""
    if args.gains is not None:
        from ..controllers.gains_file import read_gains_toml

        try:
            file_gains = read_gains_toml(args.gains, args.controller)[1]
        except UnicodeDecodeError as exc:
            raise ValueError(f"--gains {str(args.gains)!r}: not UTF-8 text (byte {exc.start}); a gains file is "
                             "UTF-8 TOML") from None
        except (ValueError, FileNotFoundError) as exc:
            raise type(exc)(f"--gains: {exc}") from None
        source = args.gains.name
    try:
        ctrl = make_controller(args.controller, TwoLinkArm.paper_nominal(), {**file_gains, **sets})
    except (ValueError, TypeError) as exc:
        # the gain may come from the file or from --set; the exported loop is the paper's two-link arm
        where = "--gains/--set" if file_gains and sets else ("--gains" if file_gains else "--set")
        hint = (" (export-c writes the paper's two-link arm: a robot's per-joint gains do not fit it)"
                if "length 2" in str(exc) else "")
        raise ValueError(f"{where}: {exc}{hint}") from None
    limit = _torque_limit(args.torque_limit)
    if args.anti_windup == "freeze" and limit is None:
        # as RunOptions rules: without a limit the freeze could never act
        raise ValueError("--anti-windup freeze needs --torque-limit (without a limit it could never act; "
                         "give --torque-limit inf to export it explicitly unlimited)")
    # export_c writes every file into a staging folder first: all of them or none land in --out
    written = export_c(ctrl, args.out, source=source, torque_limit=limit, anti_windup=args.anti_windup)
    print(f"{args.controller}: wrote {len(written)} files to {args.out} "
          f"(ft_export.h holds the gains and options); build the example with: make -C {args.out}")
    return 0


def _torque_limit(text):
    """'60' or '60,20' (inf allowed) -> two positive limits, or None."""
    if text is None:
        return None
    parts = [p.strip() for p in str(text).split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"--torque-limit must be one or two positive numbers [N m] (inf = no limit), "
                         f"got {text!r}") from None
    if len(vals) not in (1, 2) or any(not v > 0 for v in vals):
        raise ValueError(f"--torque-limit must be one or two positive numbers [N m] (inf = no limit), "
                         f"got {text!r}")
    return vals * 2 if len(vals) == 1 else vals
