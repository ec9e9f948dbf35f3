"""fixedtime: adaptive fixed-time nonsingular sliding-mode control for
Euler-Lagrange systems, its baselines, a compiled simulator and the paper's
reproduction."""

from ._cache import kernel_cache

with kernel_cache():
    # every module with compiled kernels is imported here, inside the cache context
    from . import _kernels  # noqa: F401
    from ._kernels import loop as _loop  # noqa: F401
    from .controllers import _compiled as _ccompiled  # noqa: F401
    from ._kernels import batch as _batch  # noqa: F401
    from . import bounds as _bounds  # noqa: F401

from .controllers import (ANFTSMC, ANFTSMCGains, AdaptiveFTNSM, ComputedTorque, CTCGains,
                          FTNSMGains)
from .disturbances import (CallableDisturbance, PaperDisturbance, ScaledDisturbance,
                           SinusoidalDisturbance, ZeroDisturbance)
from .plants import NLinkPlanarArm, TwoLinkArm, TwoLinkParams
from .references import (CallableReference, ConstantReference, PaperReference, QuinticReference,
                         SinusoidReference)
from .batch import BatchResult, simulate_batch
from .results import Result
from .simulate import simulate
from .realtime import RealTimeController

__version__ = "0.1.0"

__all__ = [
    "simulate", "Result", "simulate_batch", "BatchResult", "RealTimeController",
    "TwoLinkArm", "TwoLinkParams", "NLinkPlanarArm",
    "ComputedTorque", "CTCGains", "AdaptiveFTNSM", "FTNSMGains", "ANFTSMC", "ANFTSMCGains",
    "PaperReference", "ConstantReference", "SinusoidReference", "QuinticReference", "CallableReference",
    "PaperDisturbance", "ZeroDisturbance", "SinusoidalDisturbance", "ScaledDisturbance",
    "CallableDisturbance",
]
