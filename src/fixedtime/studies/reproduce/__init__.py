"""The reproduction study: the paper's Sections 4.1 and 4.2, the printed
readings, the bounds, Figures 4-10 and the claims report.

Shape shared by every study:

* :class:`ReproduceSettings` (frozen) says what to run;
* :func:`run` returns a :class:`ReproduceData` (trajectories + plain metrics);
* :func:`claims` computes the verdicts from the metrics (pure);
* :func:`write` writes metrics.json, metrics.csv, bounds.json, the figures,
  REPORT.md and REPORT.html.

:func:`reproduce` does all of it, as ``fixedtime reproduce`` does.
Metrics are per joint (reducer ``"joint"``); the definitions are those of
:mod:`fixedtime.metrics`.
"""

from __future__ import annotations

import time

from ..._io import ensure_writable_dir
from .claims import CLAIM_RULES, CLAIM_TEXT, READINGS, claims
from .study import REDUCER, SCENARIOS, ReproduceData, ReproduceSettings, analyse, report_window, run, run_all
from .write import claim_rows, markdown, markdown_to_html, metrics_table_rows, metrics_tables, write, write_metrics

Settings = ReproduceSettings

__all__ = ["ReproduceSettings", "Settings", "ReproduceData", "run", "claims", "write", "reproduce",
           "CLAIM_RULES", "CLAIM_TEXT", "READINGS", "SCENARIOS", "REDUCER", "analyse", "report_window", "run_all",
           "markdown", "markdown_to_html", "metrics_table_rows", "metrics_tables", "claim_rows", "write_metrics"]


def reproduce(out, t_final=None, progress=print, formats=None):
    """Everything ``fixedtime reproduce`` does: run, then write into ``out`` (figures in
    each of ``formats``, default png and pdf); returns the analysis data (the content of
    metrics.json)."""
    from ..._report import parse_formats

    formats = parse_formats(formats)
    say = progress or (lambda msg: None)
    t_start = time.perf_counter()
    settings = ReproduceSettings(t_final=t_final)
    out = ensure_writable_dir(out)
    say(f"fixedtime reproduce: {len(SCENARIOS)} scenarios, t_final = {settings.t_final:g} s -> {out}")
    data = run(settings, progress=say)
    files = write(data, out, elapsed=None, progress=say, formats=formats, _t_start=t_start)
    for c in data.metrics["claims"]:
        say(f"  claim {c['id']}: default {c['default']['verdict']:<7s} printed {c['printed']['verdict']}")
    n_fig = len({f.stem for f in files if f.suffix.lstrip(".") in formats})
    say(f"done in {time.perf_counter() - t_start:.1f} s: {out / 'REPORT.md'}, {out / 'REPORT.html'}, metrics.csv, "
        f"metrics.json, bounds.json, {n_fig} figures ({', '.join(formats)})")
    return data.metrics
