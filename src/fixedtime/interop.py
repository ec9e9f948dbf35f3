"""Hand results to pandas and python-control.

* :func:`result_to_pandas` - one run as a wide ``DataFrame`` indexed by ``t``
  with labelled columns ``q1, q2, ..., dq1, ..., q_ref1, ..., dq_ref1, ...,
  e1, ..., tau1, ...``, the controller state (``h1_hat, h2_hat`` for the
  FTNSM, ``b0_hat1, ..., b1_hat1, ..., b2_hat1, ...`` for the ANFTSMC) and
  ``sigma_norm`` when the controller has a sliding variable;
* :func:`batch_to_pandas` - a batch as one row per run: its status, metrics
  and the settings of the batch (plus any per-run columns you pass);
* :func:`result_to_timeresponse` - one run as a python-control
  ``TimeResponseData`` (time on the last axis; inputs ``tau*``, outputs
  ``q*``, states ``q*, dq*`` and the controller state), so that
  ``.plot()`` and python-control's analysis functions take it.

pandas and python-control are optional: ``pip install 'fixedtime[pandas]'``
or ``'fixedtime[control]'``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["result_columns", "write_csv", "read_csv_comments", "csv_comments",
           "result_to_pandas", "batch_to_pandas", "result_to_timeresponse", "state_labels"]

#: settings entries that are descriptions (reprs) rather than values; kept in ``DataFrame.attrs``
_DESCRIPTIONS = ("plant", "model", "reference", "disturbance")


def _import(name, extra):
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError as exc:  # pragma: no cover - depends on the installation
        raise ImportError(f"this needs {name}: pip install 'fixedtime[{extra}]'") from exc


def _joint(prefix, n):
    return [f"{prefix}{i + 1}" for i in range(n)]


def state_labels(controller: str | None, n: int, nx: int) -> list:
    """Names of the ``nx`` controller-state columns of an ``n``-joint run of ``controller``."""
    from .controllers import registry

    labels = registry.lookup(controller).state_labels(n) if registry.is_registered(controller) else None
    if labels is not None and len(labels) == nx:
        return list(labels)
    return _joint("xc", nx)


def _check_result(res):
    # by its fields, not isinstance: Result delegates to this module, which so stays off its import path
    if not all(hasattr(res, a) for a in ("t", "q", "dq", "q_ref", "dq_ref", "tau", "controller_state",
                                         "status", "settings")):
        raise TypeError(f"res must be a fixedtime Result, got {type(res).__name__}")


def result_columns(res) -> dict:
    """The labelled columns of one run, {name: (N,) float64 array}, in the order
    of :func:`result_to_pandas` (which adds ``t`` as the index)."""
    _check_result(res)
    n = res.n_dof
    nx = res.controller_state.shape[1]
    cols = {}
    for prefix, arr in (("q", res.q), ("dq", res.dq), ("q_ref", res.q_ref), ("dq_ref", res.dq_ref),
                        ("e", res.error), ("tau", res.tau)):
        for i, name in enumerate(_joint(prefix, n)):
            cols[name] = np.asarray(arr[:, i], dtype=np.float64)
    for j, name in enumerate(state_labels(res.settings.get("controller"), n, nx)):
        cols[name] = np.asarray(res.controller_state[:, j], dtype=np.float64)
    sig = res.sigma_norm
    if sig is not None and np.asarray(sig).size == res.t.size and (np.asarray(sig) >= 0).any():
        cols["sigma_norm"] = np.asarray(sig, dtype=np.float64)
    return cols


#: the first characters of the comment lines of :func:`write_csv`
CSV_COMMENT = "# "


def csv_comments(res) -> list:
    """The comment lines :func:`write_csv` puts above the column header: the run's status,
    ``t_stop`` and message (a diverged run is told from a short ok one), then its settings
    as JSON. ``pandas.read_csv(path, comment="#")`` and ``numpy.loadtxt`` skip them."""
    import json
    import sys

    from ._io import _plain

    # the package's version as _io's manifest reads it (importing the package here would close a circle)
    version = getattr(sys.modules.get(__package__), "__version__", None)
    head = {"fixedtime": version, "status": str(res.status), "t_stop": float(res.t_stop),
            "message": str(res.message or "")}
    return [f"result: {json.dumps(_plain(head))}",
            f"settings: {json.dumps(_plain(dict(res.settings)), default=str)}"]


def read_csv_comments(path) -> dict:
    """{"result": {...}, "settings": {...}} from the comment lines of a :func:`write_csv` file."""
    import json

    out = {}
    with open(path) as fh:
        for line in fh:
            if not line.startswith(CSV_COMMENT):
                break
            key, _, value = line[len(CSV_COMMENT):].partition(": ")
            out[key] = json.loads(value)
    return out


def write_csv(res, path):
    """Write one run as CSV: comment lines with its status, t_stop, message and settings
    (:func:`csv_comments`), a header ``t,q1,...`` (the columns of :func:`result_columns`)
    and one row per sample, every value with 17 significant digits (it reads back bit for
    bit). Read it with ``pandas.read_csv(path, comment="#")`` or
    ``numpy.loadtxt(path, delimiter=",", skiprows=3)``. Needs no pandas."""
    from ._io import atomic_path

    cols = result_columns(res)
    data = np.column_stack([np.asarray(res.t, dtype=np.float64)] + list(cols.values()))
    header = [CSV_COMMENT + c for c in csv_comments(res)] + [",".join(["t", *cols])]
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", fmt="%.17g", header="\n".join(header), comments="")
    return path


def result_to_pandas(res):
    """One run as a wide ``pandas.DataFrame`` indexed by ``t`` [s].

    Columns (n joints): ``q1..qn``, ``dq1..dqn``, ``q_ref1..``, ``dq_ref1..``,
    ``e1..`` (q - q_ref), ``tau1..`` (the torque that reached the plant), the
    controller state (see :func:`state_labels`) and ``sigma_norm`` (only for
    controllers with a sliding variable). ``df.attrs`` holds status, message,
    t_stop, wall_time and the run's settings."""
    _check_result(res)
    pd = _import("pandas", "pandas")
    cols = result_columns(res)
    df = pd.DataFrame(cols, index=pd.Index(np.asarray(res.t, dtype=np.float64), name="t"))
    df.attrs.update({"status": res.status, "message": res.message, "t_stop": float(res.t_stop),
                     "wall_time": float(res.wall_time), "settings": dict(res.settings)})
    return df


def _flatten_settings(settings, n):
    """Batch settings as flat {column: scalar}: per-joint lists become name1..namen,
    the controller's gains and options keep their own names (gains prefixed
    ``gain_``); plant / model / reference / disturbance descriptions are left out."""
    out = {}

    def put(name, v):
        if isinstance(v, (list, tuple)):
            if all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) for x in v):
                for i, x in enumerate(v):
                    out[f"{name}{i + 1}"] = float(x)
            else:
                out[name] = ",".join(str(x) for x in v)
        elif isinstance(v, dict):
            for k, x in v.items():
                put(f"{name}_{k}" if name else k, x)
        else:
            out[name] = v

    for k, v in settings.items():
        if k in _DESCRIPTIONS:
            continue
        if k == "gains" and isinstance(v, dict):
            for gk, gv in v.items():
                put(f"gain_{gk}", gv)
        elif k == "options" and isinstance(v, dict):
            for ok, ov in v.items():
                put(ok, ov)
        else:
            put(k, v)
    return out


def batch_to_pandas(batch, **per_run):
    """A :class:`~fixedtime.batch.BatchResult` as one row per run (index ``run``).

    Columns: ``status``, ``t_stop``, ``rms_error1..n``, ``max_error1..n`` (over
    ``batch.window``), ``convergence_time_<tol>_1..n`` for each tolerance,
    ``effort1..``, ``peak_tau1..``, ``tv_tau1..``, ``sigma_time``, then the
    batch's settings (the same on every row: controller, its options, gains as
    ``gain_<name>``, dt, t_final, hold, torque limit, noise, ...).

    ``per_run`` adds columns that differ between runs, which the batch itself
    does not keep: ``batch_to_pandas(b, q0=Q0)`` adds ``q01``, ``q02`` from a
    (B, n) array, a (B,) array adds one column. ``df.attrs`` holds window,
    tolerances, sigma_band, wall_time and the full settings."""
    # checked by its fields rather than by importing fixedtime.batch, which would put this
    # module (which Result imports) on a circle with simulate
    if not all(hasattr(batch, a) for a in ("status", "t_stop", "rms_error", "size", "settings")):
        raise TypeError(f"batch must be a fixedtime BatchResult, got {type(batch).__name__}")
    pd = _import("pandas", "pandas")
    B = batch.size
    n = batch.rms_error.shape[1]
    cols = {"status": np.asarray(batch.status, dtype=object), "t_stop": np.asarray(batch.t_stop, dtype=float)}
    for name in ("rms_error", "max_error"):
        arr = getattr(batch, name)
        for i in range(n):
            cols[f"{name}{i + 1}"] = arr[:, i]
    for k, tol in enumerate(batch.tolerances):
        for i in range(n):
            cols[f"convergence_time_{tol:g}_{i + 1}"] = batch.convergence_time[:, k, i]
    for name in ("effort", "peak_tau", "tv_tau"):
        arr = getattr(batch, name)
        for i in range(n):
            cols[f"{name}{i + 1}"] = arr[:, i]
    cols["sigma_time"] = batch.sigma_time
    own = set(cols)
    settings = _flatten_settings(batch.settings, n)
    for key, value in per_run.items():
        arr = np.asarray(value)
        if arr.ndim == 0 or arr.shape[0] != B or arr.ndim > 2:
            raise ValueError(f"per-run column {key!r} must have one entry (or one row) per run: shape ({B},) "
                             f"or ({B}, k), got {arr.shape}")
        names = [key] if arr.ndim == 1 else [f"{key}{j + 1}" for j in range(arr.shape[1])]
        taken = [c for c in names if c in own or c in settings or (c in cols and c not in own)]
        if taken:
            raise ValueError(f"per-run column {key!r} would replace the batch's own column {taken[0]!r} (a result "
                             "or a setting); give it another name, e.g. my_" + key)
        for j, c in enumerate(names):
            cols[c] = arr if arr.ndim == 1 else arr[:, j]
    common = {k: v for k, v in settings.items() if k not in cols}
    for k, v in common.items():
        cols[k] = [v] * B
    df = pd.DataFrame(cols, index=pd.RangeIndex(B, name="run"))
    df.attrs.update({"window": tuple(batch.window), "tolerances": tuple(batch.tolerances),
                     "sigma_band": float(batch.sigma_band), "wall_time": float(batch.wall_time),
                     "settings": dict(batch.settings)})
    return df


def result_to_timeresponse(res):
    """One run as ``control.TimeResponseData`` (time on the last axis).

    inputs: ``tau1..n`` (n, N); outputs: ``q1..n`` (n, N); states: ``q1..n,
    dq1..n`` and the controller state (2n + nx, N). ``success`` is
    ``res.ok`` and ``message`` the run's message, so a diverged run says so;
    ``params`` carries the reference ``q_ref`` (n, N) and the settings.
    ``.plot()`` draws outputs and inputs against time."""
    _check_result(res)
    ct = _import("control", "control")
    n = res.n_dof
    nx = res.controller_state.shape[1]
    t = np.asarray(res.t, dtype=np.float64)
    x = np.concatenate([res.q, res.dq, res.controller_state], axis=1).T
    name = res.settings.get("controller", "closed loop")
    return ct.TimeResponseData(
        t, np.ascontiguousarray(res.q.T), states=np.ascontiguousarray(x),
        inputs=np.ascontiguousarray(res.tau.T),
        output_labels=_joint("q", n), state_labels=_joint("q", n) + _joint("dq", n)
        + state_labels(name, n, nx), input_labels=_joint("tau", n),
        title=f"fixedtime {name}: status {res.status}", sysname=f"fixedtime {name}",
        issiso=False, success=res.ok, message=res.message or None,
        params={"q_ref": np.ascontiguousarray(res.q_ref.T), "settings": dict(res.settings),
                "t_stop": float(res.t_stop) if math.isfinite(res.t_stop) else res.t_stop})
