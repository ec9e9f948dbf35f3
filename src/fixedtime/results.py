"""Simulation results: time-major arrays plus a status (DESIGN.md principle 7)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import atomic_path

ARRAY_NAMES = ("t", "q", "dq", "q_ref", "dq_ref", "tau", "controller_state")
STATUSES = ("ok", "diverged", "non-finite")


@dataclass(frozen=True)
class Result:
    """One closed-loop run.

    Arrays are time-major: ``t`` (N,), ``q``/``dq``/``q_ref``/``dq_ref``/``tau``
    (N, n), ``controller_state`` (N, nx). ``tau`` is the torque that reached the
    plant (after saturation, if any) at each sample. ``sigma_norm`` (N,) is the
    norm of the controller's sliding variable (-1 where it has none; not saved).
    ``status`` is "ok", "diverged" or "non-finite"; a run that stopped early
    keeps every sample before ``t_stop``.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    tau: np.ndarray
    controller_state: np.ndarray
    status: str = "ok"
    message: str = ""
    t_stop: float = 0.0
    settings: dict = field(default_factory=dict)
    wall_time: float = float("nan")
    sigma_norm: np.ndarray | None = None

    def __post_init__(self):
        for name in ARRAY_NAMES:
            arr = np.asarray(getattr(self, name))
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def error(self) -> np.ndarray:
        """Tracking error e = q - q_d, (N, n)."""
        return self.q - self.q_ref

    @property
    def n_dof(self) -> int:
        return self.q.shape[1]

    def summary(self) -> str:
        from .metrics import rms_error

        parts = [f"status={self.status}"]
        try:
            rms = rms_error(self, window=(5.0, self.t[-1]) if self.t[-1] > 5.0 else None)
            parts.append("rms_error=[" + ", ".join(f"{v:.3e}" for v in rms) + "] rad")
        except ValueError:
            pass
        parts.append(f"wall={self.wall_time * 1e3:.1f} ms")
        if self.status != "ok":
            parts.append(self.message)
        return " ".join(parts)

    # ---- persistence -----------------------------------------------------------
    def save(self, path) -> Path:
        """Write a ``.npz`` with arrays t, q, dq, q_ref, dq_ref, tau,
        controller_state and a JSON ``metadata`` entry (status, message,
        t_stop, wall_time, settings). The write is atomic."""
        path = Path(path)
        meta = {"status": self.status, "message": self.message, "t_stop": self.t_stop,
                "wall_time": self.wall_time, "settings": self.settings}
        with atomic_path(path, suffix=".npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **{k: getattr(self, k) for k in ARRAY_NAMES},
                         metadata=np.array(json.dumps(meta, default=_json_default)))
        return path

    @classmethod
    def load(cls, path) -> "Result":
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in ARRAY_NAMES if k not in data]
            if missing:
                raise ValueError(f"{path}: not a fixedtime result file (missing arrays {missing})")
            arrays = {k: data[k] for k in ARRAY_NAMES}
            meta = json.loads(str(data["metadata"])) if "metadata" in data else {}
        return cls(**arrays, status=meta.get("status", "ok"), message=meta.get("message", ""),
                   t_stop=meta.get("t_stop", float(arrays["t"][-1]) if arrays["t"].size else 0.0),
                   settings=meta.get("settings", {}), wall_time=meta.get("wall_time", float("nan")))

    # ---- interop (fixedtime.interop; optional pandas / python-control) -------------
    def to_pandas(self):
        """This run as a wide ``pandas.DataFrame`` indexed by t (columns q1.., dq1..,
        q_ref1.., dq_ref1.., e1.., tau1.., controller state, sigma_norm); see
        :func:`fixedtime.interop.result_to_pandas`."""
        from .interop import result_to_pandas

        return result_to_pandas(self)

    def to_timeresponse(self):
        """This run as a python-control ``TimeResponseData`` (inputs tau, outputs q);
        see :func:`fixedtime.interop.result_to_timeresponse`."""
        from .interop import result_to_timeresponse

        return result_to_timeresponse(self)


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)
