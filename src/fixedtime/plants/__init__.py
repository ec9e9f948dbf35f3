"""Euler-Lagrange plant models."""

from .base import Plant, PlantBase
from .nlink import NLinkPlanarArm
from .twolink import TwoLinkArm, TwoLinkParams

__all__ = ["Plant", "PlantBase", "TwoLinkArm", "TwoLinkParams", "NLinkPlanarArm"]
