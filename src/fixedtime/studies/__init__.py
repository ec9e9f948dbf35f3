"""The studies built on the core: reproduce, robustness, certify, tuning, bench.

Every study is a sub-package of the same shape: a frozen settings dataclass,
``run(settings, *, executor=None, progress=None)`` returning a plain data
object, verdicts computed from that data by pure functions, and
``write(data, out_dir)`` for the Markdown, HTML, JSON and figures. The shared
plumbing (formatting, tables, JSON, saving, colours) is :mod:`fixedtime._report`;
the figures are in :mod:`fixedtime.plotting`. Import a study by name, e.g.
``from fixedtime.studies import robustness``; none is imported here.
"""

STUDIES = ("reproduce", "robustness", "certify", "tuning", "bench")
