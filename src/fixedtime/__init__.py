"""fixedtime: adaptive fixed-time nonsingular sliding-mode control for
Euler-Lagrange systems, its baselines, a compiled simulator and the paper's
reproduction.

``import fixedtime as ft`` gives the plants, controllers (and
``ft.make_controller``), references, disturbances, ``ft.paper_case``,
``ft.simulate`` / ``ft.simulate_batch`` with ``ft.RunOptions``, ``ft.Status``,
``ft.RealTimeController``, and the submodules ``ft.metrics``, ``ft.bounds`` and
``ft.robots`` (the paper's setup carried over to other robots).
``ft.PinocchioRobot`` (URDF robots) is imported on first use, so that
``import fixedtime`` does not need the optional Pinocchio library.
"""

# ruff: noqa: F401  (the imports of _load_api are the package's API, bound through globals())
from ._startup import version_only as _version_only

__version__ = "0.1.0"


def _load_api():
    """Import the public API (and with it the compiled engine) into this module."""
    global _loaded
    if _loaded:
        return
    _loaded = True  # first: the imports below look attributes up on this module
    try:
        _import_api()
    except BaseException:
        _loaded = False
        raise


def _import_api():
    from .controllers import (ANFTSMC, ANFTSMCGains, AdaptiveFTNSM, ComputedTorque, CTCGains,
                              FTNSMGains)
    from .controllers.factory import make_controller
    from .disturbances import (CallableDisturbance, PaperDisturbance, ScaledDisturbance,
                               SinusoidalDisturbance, ZeroDisturbance)
    from .plants import NLinkPlanarArm, TwoLinkArm, TwoLinkParams
    from .references import (CallableReference, ConstantReference, PaperReference, QuinticReference,
                             SinusoidReference)
    from .batch import BatchResult, simulate_batch
    from .options import RunOptions
    from .paper import paper_case
    from .results import Result
    from .simulate import simulate
    from .status import Status
    from .realtime import RealTimeController
    from ._extension import get_threads, set_threads
    globals().update({k: v for k, v in locals().items() if not k.startswith("__")})


__all__ = [
    "simulate", "Result", "simulate_batch", "BatchResult", "RealTimeController", "RunOptions", "Status",
    "paper_case", "make_controller", "PinocchioRobot", "metrics", "bounds", "robots",
    "TwoLinkArm", "TwoLinkParams", "NLinkPlanarArm",
    "ComputedTorque", "CTCGains", "AdaptiveFTNSM", "FTNSMGains", "ANFTSMC", "ANFTSMCGains",
    "PaperReference", "ConstantReference", "SinusoidReference", "QuinticReference", "CallableReference",
    "PaperDisturbance", "ZeroDisturbance", "SinusoidalDisturbance", "ScaledDisturbance",
    "CallableDisturbance", "get_threads", "set_threads",
]

#: names imported on first access: (module, attribute or None for the module itself)
_LAZY = {"PinocchioRobot": (".plants.pinocchio", "PinocchioRobot"),
         "metrics": (".metrics", None), "bounds": (".bounds", None), "robots": (".robots", None)}


_loaded = False
if not _version_only():
    _load_api()


def __getattr__(name):
    if not _loaded and not name.startswith("__"):
        _load_api()
        if name in globals():
            return globals()[name]
    if name in _LAZY:
        import importlib

        mod_name, attr = _LAZY[name]
        mod = importlib.import_module(mod_name, __name__)
        value = mod if attr is None else getattr(mod, attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
