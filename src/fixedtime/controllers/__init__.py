"""Controllers: computed torque, the adaptive FTNSM of the paper, ANFTSMC."""

from . import registry
from .anftsmc import ANFTSMC, ANFTSMCGains
from .base import ControllerBase
from .ctc import CTCGains, ComputedTorque
from .ftnsm import AdaptiveFTNSM, FTNSMGains

__all__ = ["registry", "ControllerBase", "ComputedTorque", "CTCGains", "AdaptiveFTNSM", "FTNSMGains",
           "ANFTSMC", "ANFTSMCGains"]
