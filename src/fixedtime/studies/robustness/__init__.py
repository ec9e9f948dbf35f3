"""Robustness sweeps on the paper's case 1 (issue 7).

Each sweep perturbs one factor of the paper's Section 4 setup (true plant
1.2 x nominal, disturbance (26), reference (27), Table 1 case 1) and runs the
four controller variants of :data:`VARIANTS` through
:func:`fixedtime.simulate_batch`:

===================  ==========================================================
factor               what changes
===================  ==========================================================
``torque_limit``     actuator saturation |tau_i| <= L on both joints, with
                     ``anti_windup="none"`` and ``"freeze"`` as two series
``noise_q``          Gaussian noise on the measured q (std per joint) [rad]
``noise_dq``         Gaussian noise on the measured dq (std per joint) [rad/s]
``quantization``     encoder resolution of the measured q [rad]
``control_period``   sampled-data control (zero-order hold) [s], without and
                     with a one-period delay as two series
``param_scale``      the true plant = nominal.scaled(...) with one factor for
                     the masses and inertias ("all"), masses only, inertias only
===================  ==========================================================

Every run gives one row (a dict) with its status and the metrics of
:mod:`fixedtime.metrics`, each reduced over the joints by the reducer named in
:data:`REDUCERS`: RMS tracking error over the window (``rms``: norm of the
per-joint RMS), peak |tau| (whole run, max over joints), chattering as total
variation of tau per second over the window (``tv``: max over joints) and the
RMS of tau above 20 Hz over the window (``hf``: norm over joints).

Shape: :class:`SweepConfig` (the frozen settings), :func:`run` (returns a
:class:`RobustnessData`), the verdicts of :mod:`.verdicts`, :func:`write`
(ROBUSTNESS.md, rows.csv, one figure per factor).
"""

from __future__ import annotations

from .study import (DEGRADE_FACTOR, FACTORS, HF_CUTOFF, PARAM_GROUPS, REDUCERS, RMS_FAIL, VARIANTS, Factor,
                    RobustnessData, SweepConfig, run, run_sweeps)
from .verdicts import aggregate, baseline, curves, thresholds, tolerated_range
from .write import summarize, write, write_rows

Settings = SweepConfig

__all__ = ["SweepConfig", "Settings", "RobustnessData", "run", "run_sweeps", "write", "summarize", "write_rows",
           "aggregate", "baseline", "curves", "thresholds", "tolerated_range", "FACTORS", "Factor", "VARIANTS",
           "PARAM_GROUPS", "REDUCERS", "RMS_FAIL", "DEGRADE_FACTOR", "HF_CUTOFF"]
