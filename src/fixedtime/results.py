"""Simulation results: time-major arrays plus a status."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._io import atomic_path
from .status import STATUS_VALUES, Status

ARRAY_NAMES = ("t", "q", "dq", "q_ref", "dq_ref", "tau", "controller_state")
#: The status strings in kernel-code order (kept for old imports; see :class:`Status`).
STATUSES = STATUS_VALUES


@dataclass(frozen=True)
class Result:
    """One closed-loop run.

    Arrays are time-major: ``t`` (N,), ``q``/``dq``/``q_ref``/``dq_ref``/``tau``
    (N, n), ``controller_state`` (N, nx). ``tau`` is the torque that reached the
    plant (after saturation, if any) at each sample. ``sigma_norm`` (N,) is the
    norm of the controller's sliding variable (-1 where it has none; not saved).
    ``status`` is a :class:`~fixedtime.status.Status` ("ok", "diverged" or
    "non-finite"; it compares equal to those strings); a run that stopped early
    keeps every sample before ``t_stop``.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    tau: np.ndarray
    controller_state: np.ndarray
    status: Status = Status.OK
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
        object.__setattr__(self, "status", Status.parse(self.status))

    @property
    def ok(self) -> bool:
        return self.status is Status.OK

    @property
    def error(self) -> np.ndarray:
        """Tracking error e = q - q_ref, (N, n)."""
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
        if self.status is not Status.OK:
            parts.append(self.message)
        return " ".join(parts)

    # ---- persistence -----------------------------------------------------------
    def save(self, path) -> Path:
        """Write a ``.npz`` with arrays t, q, dq, q_ref, dq_ref, tau,
        controller_state and a JSON ``metadata`` entry (status, message,
        t_stop, wall_time, settings). The write is atomic."""
        path = Path(path)
        meta = {"status": self.status.value, "message": self.message, "t_stop": self.t_stop,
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


def make_result(setup, status, klast, out_q, out_dq, out_tau, out_xc, out_sig, wall, save_every=1) -> Result:
    """A :class:`Result` from a loop's output buffers (the compiled and the
    Python loop share it): ``status`` is the kernel code, ``klast`` the last
    step reached, ``setup`` the prepared run (:func:`fixedtime.simulate.prepare`)."""
    keep = klast // save_every + 1
    idx = np.arange(keep) * save_every
    t = setup.t0 + idx * setup.dt
    st = Status.from_code(status)
    t_stop = setup.t0 + klast * setup.dt
    return Result(t=t, q=out_q[:keep].copy(), dq=out_dq[:keep].copy(),
                  q_ref=setup.ref_q[2 * idx].copy(), dq_ref=setup.ref_dq[2 * idx].copy(),
                  tau=out_tau[:keep].copy(), controller_state=out_xc[:keep].copy(),
                  status=st, message=st.message(t_stop=t_stop, kept=keep, bound=setup.bound),
                  t_stop=t_stop, settings=setup.settings, wall_time=wall, sigma_norm=out_sig[:keep].copy())


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    return repr(o)
