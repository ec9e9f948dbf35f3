"""``fixedtime bench``: measure speed on this machine and print the table."""

from __future__ import annotations

import argparse
import json


def register(sub):
    p = sub.add_parser(
        "bench", help="measure simulation, batch, real-time and start-up speed on this machine",
        description="Time one 30 s run per controller (compiled and as plain Python), batch throughput "
                    "for B = 100 / 1,000 / 10,000 on one and on all threads, the memory of 10,000 runs, "
                    "the real-time step latency and the new-process start-up time with a warm and a cold "
                    "compile cache; print a table with the targets met or missed.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--json", type=str, default=None, metavar="FILE", help="also write every number as JSON")
    p.add_argument("--quick", action="store_true",
                   help="shrink every size (about a minute instead of many; a smoke test: nothing is judged "
                        "against the targets)")
    p.add_argument("--markdown", type=str, default=None, metavar="FILE", help="also write the table as Markdown")
    p.set_defaults(func=run)


def run(args) -> int:
    from .._io import atomic_paths
    from ..studies.bench import format_report, run_benchmark

    from .._io import check_output

    # both files checked before the benchmark runs (minutes)
    args.json = None if args.json is None else check_output(args.json, kind="file", flag="--json",
                                                                suffixes={".json": "the measurements as JSON"})
    args.markdown = None if args.markdown is None else check_output(
        args.markdown, kind="file", flag="--markdown", suffixes={".md": "the table as Markdown"})
    if args.json is not None and args.markdown is not None and args.json.resolve() == args.markdown.resolve():
        raise ValueError("--json and --markdown name the same file")
    res = run_benchmark(quick=args.quick, log=lambda msg: print(msg, flush=True))
    table = format_report(res)
    if args.quick:  # no verdicts: drop the targets' table, which has no rows
        table = table.replace("\n\n| target | measured | limit |  |\n|---|---|---|---|", "")
        table += ("\n\n--quick is a smoke test: its shrunk sizes are not judged against the targets "
                  "(run 'fixedtime bench' without --quick to measure).")
    print()
    print(table)
    texts = {}
    if args.json is not None:
        texts[args.json] = json.dumps(res, indent=2) + "\n"
    if args.markdown is not None:
        texts[args.markdown] = table + "\n"
    with atomic_paths(list(texts)) as tmps:  # both files or neither
        for tmp, text in zip(tmps, texts.values()):
            tmp.write_text(text)
    return 0
