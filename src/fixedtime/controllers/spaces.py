"""Search spaces of the controllers' gains, for tuning (``fixedtime.studies.tuning``).

Each controller class owns its space: its ``tuning_space`` class method
(``AdaptiveFTNSM.tuning_space()`` is :func:`ftnsm_space`, defined in ``ftnsm.py``
beside the gains it describes), built from (and validated by) its gains
dataclass. :func:`search_space` and :func:`robot_space` find a space by controller
name through the registry.

A space is a list of :class:`Param` (the tuner's coordinates: name, range,
log scale, integer or float) and a map ``build(params) -> gain kwargs`` that
turns coordinates into gains. Validity rules that a box cannot express are
built into the coordinates, so that every point of the box is a valid gain set:

* odd integers: ``Theta2 = 2 k + 1`` with integer ``k``;
* orderings: ``Theta1 = Theta2 + 2 gap`` with integer ``gap >= 1`` (so
  Theta1 > Theta2, both odd), ``Theta4 = Theta3 + 2 gap`` (Theta4 > Theta3),
  ``phi1 = phi2 + 2 gap``; ANFTSMC ``alpha = beta + gap`` with ``gap > 0``;
* open intervals: ``0 < varphi < 1``, ``1 < beta < 2`` by bounds strictly inside;
* positivity: every other range has a positive lower bound.

``encode(gains)`` maps a gain set back to coordinates (used to start a study
from the paper's gains); it raises ``ValueError`` if the gains lie outside
the box.
"""

from __future__ import annotations

from ._space import Param, SearchSpace, _pair, _plain, tie_joints  # noqa: F401 - the public names
from .anftsmc import anftsmc_space
from .ctc import ctc_space
from .ftnsm import ftnsm_space

__all__ = ["Param", "SearchSpace", "tie_joints", "search_space", "robot_space", "ctc_space", "ftnsm_space",
           "anftsmc_space"]


def search_space(controller: str) -> SearchSpace:
    """The two-joint search space of the registered controller ``controller``
    (its class's :meth:`~fixedtime.controllers.base.ControllerBase.search_space`)."""
    from .registry import is_registered, lookup, tunable_names

    if not is_registered(controller) or not lookup(controller).has_search_space():
        raise ValueError(f"no search space for controller {controller!r}; available: {', '.join(tunable_names())}")
    return lookup(controller).search_space(2)


def robot_space(controller: str) -> SearchSpace:
    """The search space of ``controller`` for a robot of any number of joints:
    its two-joint space with each per-joint pair of its class's ``SHARED_GAINS``
    (CTC Kp, Kd; ANFTSMC alpha1, alpha2, k; FTNSM a1, a2) tied into one coordinate
    that every joint shares (:func:`tie_joints`)."""
    search_space(controller)  # ValueError naming the tunable controllers
    from .registry import lookup

    return lookup(controller).search_space(None)


