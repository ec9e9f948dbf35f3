"""Gain tuning: a robust, limit-constrained objective searched with Optuna.

The paper (Remark 3) picked its gains by trial and error. This module tunes
every controller the same way, so that they can be compared at their best:

* **Ensemble** (:func:`make_ensemble`): B seeded runs; each starts from one of
  the Table 1 initial states plus a uniform offset (``q0_spread`` rad per
  joint) and runs on a true plant whose m1, m2, J1, J2 are the nominal values
  times independent factors uniform in ``1.2 +- param_spread`` (the paper's
  true plant is exactly 1.2 x nominal). The controllers keep the paper's
  nominal model; the disturbance is (26).
* **Objective** (:func:`evaluate`): the whole ensemble runs in one
  :func:`fixedtime.simulate_batch` call (metrics only). The score is the
  worst run's RMS tracking error, ``sqrt(rms_1^2 + rms_2^2)`` over the window
  ``[transient, t_final]``, provided every run stays finite and within the
  shared :class:`Limits` (peak |tau_i| over the whole run, and chattering =
  total variation of tau_i per second over the window). Otherwise the score is
  ``PENALTY`` plus a measure of how badly the limits were broken, so the
  samplers are steered back to the feasible set instead of crashing.
* **Search** (:func:`tune`): Optuna's CMA-ES (default) or TPE sampler over the
  controller's search space (``fixedtime.controllers.spaces``). The study is
  stored in a database (default ``sqlite:///DIR/study.db``): killing the
  command and running it again continues the same study; a shared database
  URL (PostgreSQL, MySQL) lets several machines work on one study. The first
  trial of a new study is the paper's gain set.
* **Comparison** (:func:`compare`): paper versus tuned gains for every tuned
  controller, on the paper's case 1 (30 s) and on a held-out ensemble drawn
  with another seed; writes a table, a figure and ``SUMMARY.md``.

Optuna is an optional dependency: ``pip install 'fixedtime[tune]'``.

Shape: :class:`ObjectiveSpec` (the frozen settings of a study, :mod:`.objective`),
:func:`run` / :func:`tune` (one Optuna study, :mod:`.study`), :func:`compare`
(paper vs tuned data and verdicts, :mod:`.compare`) and the gains files
(:mod:`fixedtime.controllers.gains_file`). Joint reducers: RMS norm, peak max, TV max.
"""

from __future__ import annotations

from .compare import ON_PAR, compare
from ...controllers.gains_file import read_gains_toml, write_gains_toml
from .objective import (PENALTY, REDUCERS, TUNABLE, Ensemble, Evaluation, Limits, ObjectiveSpec, build_controller,
                        evaluate, heldout_ensemble, heldout_seed, make_ensemble, objective_ensemble, score_runs)
from .study import SAMPLERS, STORAGE_SCHEMES, TuneResult, _print, check_storage, mask_url, tune

Settings = ObjectiveSpec


def run(controller, settings: ObjectiveSpec | None = None, *, executor=None, progress=_print, **kwargs) -> TuneResult:
    """:func:`tune` in the studies' common shape: ``settings`` is the objective
    (:class:`ObjectiveSpec`), the other keywords those of :func:`tune`. Each
    trial's ensemble already runs on all cores; ``executor`` is accepted for the
    common shape and not used (Optuna schedules the trials)."""
    return tune(controller, spec=ObjectiveSpec() if settings is None else settings, progress=progress, **kwargs)


__all__ = ["tune", "run", "compare", "read_gains_toml", "write_gains_toml", "ObjectiveSpec", "Settings", "Limits",
           "Ensemble", "Evaluation", "TuneResult", "make_ensemble", "objective_ensemble", "heldout_ensemble",
           "heldout_seed", "evaluate", "score_runs", "build_controller", "PENALTY", "TUNABLE", "SAMPLERS", "ON_PAR",
           "REDUCERS", "STORAGE_SCHEMES", "check_storage", "mask_url"]
