"""The reduced sliding dynamics of Theorem 1 for the certificate.

One solver serves the package: :func:`fixedtime.bounds.reduced_times`. The
certificate's stop test is the max over joints, max_i |z1_i| <= tol, so this
module only fixes that norm (the reproduction report uses the 2-norm).
"""

from __future__ import annotations

from ... import bounds

#: The joint norm of the certificate's stop test (stated in CERTIFICATE.md).
NORM = "max"


def reduced_times(z0, gains=None, tolerances=(0.1, 0.01, 0.001), surface="ftnsm", theta_switch="norm",
                  t_max=1e3, rtol=1e-10, atol=1e-12):
    """Times [s] at which the reduced sliding dynamics from each row of ``z0``
    (B, n) first satisfy max_i |z1_i| <= tol, for each tolerance, and reach
    z1 = 0: returns (T (B, K), T0 (B,)); inf if not before ``t_max``."""
    return bounds.reduced_times(z0, gains, tolerances, surface, theta_switch, norm=NORM,
                                t_max=t_max, rtol=rtol, atol=atol)
