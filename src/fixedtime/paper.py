"""The paper's simulation setup (Section 4) in one place."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .disturbances import PaperDisturbance
from .plants import TwoLinkArm
from .references import PaperReference

#: Table 1: initial joint positions [rad]; initial velocities are zero.
CASES = {1: (0.5, 0.2), 2: (1.0, -0.5), 3: (-0.2, 0.6)}

#: Section 4.1: the time MATLAB took for a 30 s simulation [s].
MATLAB_TIMES = {"ctc": 1.50, "anftsmc": 2.80, "ftnsm": 3.51}

T_FINAL = 30.0
DT = 1e-3


@dataclass(frozen=True)
class PaperSetup:
    plant: TwoLinkArm
    model: TwoLinkArm
    reference: PaperReference
    disturbance: PaperDisturbance
    q0: np.ndarray
    dq0: np.ndarray


def paper_case(case: int = 1) -> PaperSetup:
    """True plant, nominal model, reference (27), disturbance (26) and the
    initial state of Table 1 case 1, 2 or 3."""
    if case not in CASES:
        raise ValueError(f"case must be one of {sorted(CASES)} (Table 1), got {case!r}")
    return PaperSetup(plant=TwoLinkArm.paper_true(), model=TwoLinkArm.paper_nominal(),
                      reference=PaperReference(), disturbance=PaperDisturbance(),
                      q0=np.array(CASES[case], dtype=float), dq0=np.zeros(2))
