"""The paper's setup carried over to other robots: disturbance, uncertainty, gains.

The paper sizes its disturbance (26) and its robust gains for one two-link arm.
For another robot (a :class:`~fixedtime.plants.pinocchio.PinocchioRobot`, or
any plant) this module gives

* :func:`robot_disturbance`: (26) at the paper's acceleration level, per joint;
* :func:`acceleration_uncertainty` / :func:`paper_uncertainty`: the lumped
  uncertainty the robust terms must dominate [rad/s^2];
* :func:`robust_gain_scale` (kappa) and :func:`scaled_gain_settings`: the
  paper's robust gains scaled by kappa;
* :func:`robot_case`: the counterpart of :func:`fixedtime.paper.paper_case`, with its
  defaults declared once in :data:`ROBOT_DEFAULTS` (the command line's robot flags, the
  explorer and the studies read them there).

Nothing here needs Pinocchio except :func:`robot_case` given a robot name or URDF.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validate import disturbance_like, finite_float, plant_like, vector
from .disturbances import JointDisturbance, PaperDisturbance, ZeroDisturbance
from .paper import PaperSetup
from .plants import TwoLinkArm
from .plants.pinocchio import PinocchioRobot
from .references import SinusoidReference

__all__ = ["PAPER_M11", "robot_disturbance", "acceleration_uncertainty", "paper_uncertainty",
           "robust_gain_scale", "scaled_gain_settings", "robot_case", "RobotCaseDefaults", "ROBOT_DEFAULTS",
           "JointDisturbance"]


#: M11 of the paper's true arm at q = 0 [kg m^2]: J1 + (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2.
PAPER_M11 = 6.0 + 2.4 * 1.0 + 1.8 * 0.64 + 2 * 1.8 * 0.8


def _home(plant):
    """The plant's home posture (:meth:`PinocchioRobot.home`); q = 0 for a plant without one."""
    plant_like("plant", plant)
    return plant.home() if hasattr(plant, "home") else np.zeros(plant.n_dof)


def robot_disturbance(plant, scale=1.0, q=None) -> JointDisturbance:
    """The paper's disturbance (26) carried over to an n-joint robot at the same
    acceleration level.

    On the paper's arm, (26)'s 2 N m acts on M11(0) = 12.4 kg m^2: about 0.16 rad/s^2.
    Joint i of the robot gets the shape of (26) (:class:`JointDisturbance`) with amplitude
    ``scale * M_ii(q) / 12.4``, M_ii its own diagonal inertia at ``q`` (default: the home
    posture; q = 0 for a plant without one), so every joint sees the acceleration the paper's joint 1 sees. (The paper's
    2 N m on a Panda wrist of about 0.02 kg m^2 would be some 100 rad/s^2.)"""
    q = _home(plant) if q is None else vector("q", q, plant_like("plant", plant).n_dof)
    s = finite_float("scale", scale, nonnegative=True)
    return JointDisturbance(tuple((s * np.diag(plant.mass_matrix(q)) / PAPER_M11).tolist()))


def acceleration_uncertainty(plant, model, q, disturbance=None) -> float:
    """Size of the lumped uncertainty the robust terms must dominate, in rad/s^2:
    ``||M0^-1 (G - G0)||_inf + ||M0^-1 d_peak||_inf`` at the posture ``q``, with G the
    true gravity, G0 and M0 the nominal model's and d_peak the per-joint peak of the
    disturbance over t in [0, 2 pi]. For the paper's arm at q = 0 with (26) it is
    0.57 + 0.20 = 0.77 rad/s^2 (:func:`paper_uncertainty`)."""
    n = plant_like("plant", plant).n_dof
    if plant_like("model", model).n_dof != n:
        raise ValueError(f"model has {model.n_dof} degrees of freedom but the plant has {n}")
    q = vector("q", q, n)
    if disturbance is not None:
        disturbance_like("disturbance", disturbance, n)
    M0 = model.mass_matrix(q)
    u = np.abs(np.linalg.solve(M0, plant.gravity(q) - model.gravity(q))).max()
    if disturbance is not None:
        peak = np.abs(disturbance.evaluate(np.linspace(0.0, 2 * np.pi, 20001))).max(axis=0)
        u += np.abs(np.linalg.solve(M0, peak)).max()
    return float(u)


def paper_uncertainty() -> float:
    """:func:`acceleration_uncertainty` of the paper's Section 4 setup at q = 0."""
    return acceleration_uncertainty(TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal(), np.zeros(2),
                                    PaperDisturbance())


def robust_gain_scale(plant, model, disturbance=None, q=None) -> float:
    """kappa = (this robot's lumped uncertainty) / (the paper's), both in rad/s^2 and
    never below 1: how much larger the robust terms must be than the paper sized them."""
    q = _home(plant) if q is None else q
    return max(1.0, acceleration_uncertainty(plant, model, q, disturbance) / paper_uncertainty())


def scaled_gain_settings(controller: str, kappa: float) -> dict:
    """Gain settings (for ``make_controller``) that scale the paper's robust terms by kappa:
    the controller class's own rule (``scaled_gain_settings`` of its class).

    FTNSM: the reaching gains alpha3, alpha4, alpha5 (rad/s^2 per unit sigma) times kappa,
    and the leakage d1, d2 of (24) divided by kappa, since the adaptation settles at
    h1 = ||sigma|| / d1, h2 = ||sigma|| G / d2, so the robust bound h1 + h2 G it can hold at
    a given ||sigma|| scales as 1/d. ANFTSMC: its constant robust term xi times kappa. CTC
    has no robust term: nothing changes."""
    from .controllers import registry

    k = finite_float("kappa", kappa, positive=True)
    if not registry.is_registered(controller):
        raise ValueError(f"controller must be one of {', '.join(registry.names())}; got {controller!r}")
    return registry.lookup(controller).scaled_gain_settings(k)


@dataclass(frozen=True)
class RobotCaseDefaults:
    """The settings of :func:`robot_case` when none is given: the paper's setup carried over.

    mass_error: the controller's model has link masses and inertias ``1 - mass_error`` times
    the robot's (0.1: 10 % low; the paper's nominal arm is 1/6 low); amplitude
    [rad], omega [rad/s]: the joint sinusoid around the home posture; disturbance_scale:
    the paper's (26) at the paper's acceleration level (:func:`robot_disturbance`) times
    this, 1 = the paper's level (0 = none); locked_joints: None, the robot's own (the
    Panda's fingers)."""

    mass_error: float = 0.1
    amplitude: float = 0.2
    omega: float = 1.0
    disturbance_scale: float = 1.0
    locked_joints: tuple | None = None


#: the one declaration of the robot case's defaults: :func:`robot_case`'s keywords, the
#: ``--robot`` flags of ``fixedtime simulate`` / ``explore``, the explorer's robot spec and
#: the studies' robot cases all read them here
ROBOT_DEFAULTS = RobotCaseDefaults()


def robot_case(robot="panda", *, mass_error=ROBOT_DEFAULTS.mass_error, amplitude=ROBOT_DEFAULTS.amplitude,
               omega=ROBOT_DEFAULTS.omega, disturbance_scale=ROBOT_DEFAULTS.disturbance_scale,
               locked_joints=ROBOT_DEFAULTS.locked_joints, armature=0.0, inertia="check"):
    """The robot counterpart of :func:`fixedtime.paper.paper_case`: (plant, nominal model,
    reference, disturbance, q0, dq0).

    The true plant is the URDF robot; the controller's model has every link mass and
    inertia (and the armature) scaled by ``1 - mass_error``; the reference is a joint-space
    sinusoid of ``amplitude`` [rad] and ``omega`` [rad/s] around the home posture (phase 0,
    so q_ref(0) = home but dq_ref(0) != 0: the run starts with a velocity error); the
    disturbance is :func:`robot_disturbance` times ``disturbance_scale`` (0 = none);
    q0 = home, dq0 = 0. ``inertia``: what to do with a URDF link whose rotational inertia no
    body has (:class:`~fixedtime.plants.pinocchio.PinocchioRobot`'s ``inertia``: ``"check"``
    refuses it, ``"balance"`` or ``"from-geometry"`` repair it); not used when ``robot`` is a
    PinocchioRobot already. The defaults are :data:`ROBOT_DEFAULTS`."""
    me = finite_float("mass_error", mass_error)
    if not -1.0 < me < 1.0:
        raise ValueError(f"mass_error must be in (-1, 1) (0.1 = nominal masses 10 % low), got {me!r}")
    plant = robot if isinstance(robot, PinocchioRobot) else PinocchioRobot(
        robot, locked_joints=locked_joints, armature=armature, inertia=inertia)
    model = plant.nominal(1.0 - me)
    home = plant.home()
    ref = SinusoidReference(offset=tuple(home), amplitude=amplitude, omega=omega)
    ds = finite_float("disturbance_scale", disturbance_scale, nonnegative=True)
    if ds > 0:
        dist = robot_disturbance(plant, ds)
    else:
        dist = ZeroDisturbance(plant.n_dof)
    return PaperSetup(plant=plant, model=model, reference=ref, disturbance=dist, q0=home, dq0=np.zeros(plant.n_dof))
