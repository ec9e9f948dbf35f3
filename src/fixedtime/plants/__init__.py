"""Euler-Lagrange plant models."""

from .base import Plant, PlantBase
from .nlink import NLinkPlanarArm
from .twolink import TwoLinkArm, TwoLinkParams

__all__ = ["Plant", "PlantBase", "TwoLinkArm", "TwoLinkParams", "NLinkPlanarArm", "PinocchioRobot"]


def __getattr__(name):
    # PinocchioRobot needs the optional 'robots' extra: import it only when asked for
    if name == "PinocchioRobot":
        from .pinocchio import PinocchioRobot

        return PinocchioRobot
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
