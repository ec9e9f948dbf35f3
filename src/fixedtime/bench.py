"""The benchmark (moved to :mod:`fixedtime.studies.bench`).

Kept for users' scripts: ``from fixedtime.bench import run_benchmark, format_report`` still works.
"""

from .studies.bench import *  # noqa: F401,F403
from .studies.bench import __all__  # noqa: F401
