"""The reproduction report (moved to :mod:`fixedtime.studies.reproduce`).

Kept for users' scripts: ``from fixedtime.report import reproduce`` still works.
"""

from ._report import fmt  # noqa: F401
from ._report import from_json_number as _f  # noqa: F401
from .studies.reproduce import CLAIM_RULES, CLAIM_TEXT, READINGS, claims, reproduce  # noqa: F401

__all__ = ["reproduce", "claims", "CLAIM_RULES", "CLAIM_TEXT", "READINGS", "fmt"]
