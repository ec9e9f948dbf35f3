"""``fixedtime reproduce``: the paper's Sections 4.1 and 4.2, the printed
readings, the bounds, Figures 4-10 and the claims report in one command."""

from __future__ import annotations

import argparse


from . import add_format_flag, formats_from_args


def register(sub):
    p = sub.add_parser(
        "reproduce", help="reproduce the paper: simulations, figures 4-10, metrics, bounds, claims report",
        description="Run the paper's Section 4.1 comparison (CTC, ANFTSMC, FTNSM, case 1), Section 4.2 "
                    "(FTNSM, Table 1 cases 1-3) and the printed readings of docs/paper-notes.md; write the figures "
                    "(PNG at 300 dpi and PDF by default), metrics.csv, metrics.json, bounds.json, REPORT.md and "
                    "REPORT.html to DIR.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", type=str, default="fixedtime-results", metavar="DIR",
                   help="output folder (created if needed)")
    p.add_argument("--t-final", type=float, default=None, metavar="T",
                   help="horizon [s] (default: the paper's 30 s; shorter horizons are for quick checks)")
    add_format_flag(p)
    p.set_defaults(func=run)
    return p


def run(args):
    import math

    from .._io import check_output
    from ..studies.reproduce import reproduce

    args.out = check_output(args.out, kind="dir", flag="--out")
    formats = formats_from_args(args)

    if args.t_final is not None and not (math.isfinite(args.t_final) and args.t_final > 0):
        raise ValueError(f"--t-final must be a positive number of seconds, got {args.t_final!r}")
    reproduce(args.out, t_final=args.t_final, progress=lambda s: print(s, flush=True), formats=formats)
    return 0
