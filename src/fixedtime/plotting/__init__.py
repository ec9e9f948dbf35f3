"""Every figure of the package. Each function returns ``(fig, axes)`` and
never calls ``show()``; :func:`save_figures` writes a figure in each format
asked for (PNG at 300 dpi, PDF, SVG) atomically and closes it. The studies
(``fixedtime.studies``) call these. Every figure has the look of :mod:`.style`:
one or two journal columns wide (3.5 / 7.2 in), text of at least 8 pt, no
in-figure title (captions belong to the report), and one colour-blind-safe
colour, line style and marker per controller (:func:`style_of`).

* paper layout (:mod:`.paper`): :func:`plot_tracking`, :func:`plot_errors`,
  :func:`plot_control`, :func:`plot_bounds_check`;
* robustness sweeps (:mod:`.robustness`): :func:`plot_factor`;
* certification (:mod:`.certify`): :func:`plot_certify_closed_loop`,
  :func:`plot_certify_reduced`, :func:`plot_certify_remark2`;
* gain tuning (:mod:`.tuning`): :func:`plot_history`, :func:`plot_comparison`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from .._report import save_figure, save_figures  # noqa: E402
from .certify import plot_certify_closed_loop, plot_certify_reduced, plot_certify_remark2  # noqa: E402
from .paper import plot_bounds_check, plot_control, plot_errors, plot_tracking  # noqa: E402
from .robustness import plot_factor  # noqa: E402
from .style import MIN_TEXT_PT, ONE_COLUMN, TWO_COLUMN, color_of, smallest_text, style_of  # noqa: E402
from .tuning import plot_comparison, plot_history  # noqa: E402

__all__ = ["plot_tracking", "plot_errors", "plot_control", "plot_bounds_check", "plot_factor",
           "plot_certify_closed_loop", "plot_certify_reduced", "plot_certify_remark2", "plot_history",
           "plot_comparison", "save_figure", "save_figures", "style_of", "color_of", "smallest_text",
           "MIN_TEXT_PT", "ONE_COLUMN", "TWO_COLUMN"]
