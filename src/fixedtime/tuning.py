"""Gain tuning (moved to :mod:`fixedtime.studies.tuning`).

Kept for users' scripts: ``from fixedtime.tuning import tune, read_gains_toml`` still works.
"""

from .studies.tuning import *  # noqa: F401,F403
from .studies.tuning import __all__, _print  # noqa: F401
