"""Certify the fixed-time claim at scale: settling time against initial error.

``certify()`` samples initial tracking errors log-uniformly in magnitude (positions
[rad] and velocities [rad/s], independent magnitudes, uniformly random directions)
and measures, for each sample,

* the **closed loop** (the paper's true plant, nominal model, disturbance (26),
  reference (27), started at q0 = q_d(0) + e0, dq0 = dq_d(0) + de0) under the
  adaptive FTNSM with each sliding variable of Remark 2 (``surface`` = ``ftnsm``,
  ``huang_jia``, ``ni``, same gains) and under CTC and ANFTSMC as references:
  run with :func:`fixedtime.simulate_batch` in metrics mode; per run the status,
  the time after which max_i |e_i| stays within each tolerance until the end of
  the horizon, and the time after which ||sigma|| stays within its residual band;
* the **reduced sliding dynamics** of Theorem 1, dz1/dt = -chi(z1) (a1 sig^Theta(z1)
  + a2 sig^(T3/T4)(z1)), from the same position errors e0, for each surface: the
  time at which max_i |z1_i| first drops to each tolerance and the time at which
  z1 reaches 0 exactly (this dynamics is monotone, so "enter" is "enter and stay").

With ``robot`` (:class:`CertifySettings`) the same parts run on a URDF robot's case
(:mod:`.case`): initial errors in R^n, the robust gains scaled by kappa, the physical
part against the URDF's effort limits per joint; the continuous-time part runs on the
paper's arm only.

Work is split into chunks written to ``DIR/chunks/`` as they finish (atomically),
so an interrupted run resumes from its partial results, and the chunks run on
any ``concurrent.futures.Executor``. The outcome is ``DIR/certificate.npz`` (every
per-run number), figures, and ``DIR/CERTIFICATE.md`` whose verdicts are computed
from the data.

Error measure: the **max over joints** (infinity norm) of |e_i| (closed loop) and
of |z1_i| (reduced dynamics). The x-axis "initial error magnitude" of the
closed-loop figures is the 2-norm of the stacked vector (e0 [rad], de0 [rad/s]);
for the reduced dynamics it is ||e0||.

Shape: :class:`CertifySettings` (frozen settings, :mod:`.settings`), :func:`run`
(chunks on any executor, :mod:`.chunks`; returns a :class:`Certificate`),
:func:`summarize` (verdicts, pure, :mod:`.verdicts`), :func:`write`
(certificate.npz, figures, CERTIFICATE.md, :mod:`.write`). The reduced
dynamics solver is :mod:`.reduced`. :func:`certify` runs and writes.
"""

from __future__ import annotations

from .reduced import reduced_times
from .settings import CLOSED_LOOP_CONFIGS, STATUS_CODES, STATUS_NAMES, SURFACES, CertifySettings, sample_initial_errors
from .study import Certificate, bound_lines, certify, run
from .verdicts import CLOSED_LOOP_BOUND, LATE_FRACTION, REDUCER, SURFACE_BOUND, initial_magnitude, summarize
from .write import make_figures, render_markdown, write

Settings = CertifySettings

__all__ = ["certify", "run", "write", "summarize", "CertifySettings", "Settings", "Certificate",
           "sample_initial_errors", "reduced_times", "bound_lines", "initial_magnitude", "render_markdown",
           "make_figures", "CLOSED_LOOP_CONFIGS", "SURFACES", "STATUS_CODES", "STATUS_NAMES", "CLOSED_LOOP_BOUND",
           "SURFACE_BOUND", "LATE_FRACTION", "REDUCER"]
