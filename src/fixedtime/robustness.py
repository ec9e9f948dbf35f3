"""Robustness sweeps (moved to :mod:`fixedtime.studies.robustness`).

Kept for users' scripts: ``from fixedtime.robustness import SweepConfig, run_sweeps`` still works.
"""

from .studies.robustness import *  # noqa: F401,F403
from .studies.robustness import __all__  # noqa: F401
