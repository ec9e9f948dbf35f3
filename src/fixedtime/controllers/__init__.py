"""Controllers: computed torque, the adaptive FTNSM of the paper, ANFTSMC."""

from .anftsmc import ANFTSMC, ANFTSMCGains
from .base import ControllerBase
from .ctc import CTCGains, ComputedTorque
from .ftnsm import AdaptiveFTNSM, FTNSMGains

__all__ = ["ControllerBase", "ComputedTorque", "CTCGains", "AdaptiveFTNSM", "FTNSMGains",
           "ANFTSMC", "ANFTSMCGains"]
