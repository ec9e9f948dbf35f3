"""Certification of the fixed-time claim (moved to :mod:`fixedtime.studies.certify`).

Kept for users' scripts: ``from fixedtime.certify import certify, CertifySettings`` still works.
"""

from .studies.certify import (CLOSED_LOOP_CONFIGS, SURFACES, Certificate, CertifySettings,  # noqa: F401
                              certify, reduced_times, sample_initial_errors)

__all__ = ["certify", "CertifySettings", "Certificate", "sample_initial_errors", "reduced_times",
           "CLOSED_LOOP_CONFIGS", "SURFACES"]
