"""Robots described by a URDF, through Pinocchio (optional extra ``fixedtime[robots]``).

``PinocchioRobot("panda", locked_joints=[...])`` or ``PinocchioRobot("my_arm.urdf")``
is a plant like :class:`~fixedtime.plants.TwoLinkArm`: it exposes ``mass_matrix``
(``pin.crba``), ``coriolis`` (``pin.computeCoriolisMatrix``, the Christoffel-consistent
matrix, so dM/dt - 2C is skew-symmetric), ``gravity`` (``pin.computeGeneralizedGravity``),
``bias`` (``pin.rnea`` at zero acceleration) and ``forward_dynamics`` (``pin.aba``).
Its ``kernel_spec`` is the compiled kinematic-tree family (:mod:`fixedtime.plants.tree`,
parameters from :meth:`PinocchioRobot.tree_params`), so :func:`fixedtime.simulate` runs
it in the compiled loop; Pinocchio stays the reference the tree is tested against.

The paper's split between the simulated ("true") plant and the controller's nominal
model carries over through :meth:`PinocchioRobot.nominal`, which scales every link mass,
every link's rotational inertia and the joint armature (the analogue of the paper's
rotor inertias J1, J2): the paper's nominal arm is its true arm scaled by 5/6.

Robot names are looked up among the URDFs installed by the ``example-robot-data``
wheel (under its ``share/example-robot-data/robots`` data folder). The separate
``example-robot-data-loaders`` package pins an older data release, so it is not used:
nothing is downloaded.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._validate import finite_float, vector
from ..disturbances import Disturbance
from .base import PlantBase

_INSTALL = "pip install 'fixedtime[robots]'"

#: Fixed-base arms shipped by example-robot-data: name -> (URDF relative to the robots
#: folder, joints locked by default, home posture or None for the neutral one).
ROBOTS = {
    "panda": ("panda_description/urdf/panda.urdf", ("panda_finger_joint1", "panda_finger_joint2"),
              (0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4)),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", (), (0.0, -math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0)),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", (), (0.0, -math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0)),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", (), (0.0, -math.pi / 2, math.pi / 2, 0.0, 0.0, 0.0)),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", (), None),
    "z1": ("z1_description/urdf/z1.urdf", (), None),
    "so100": ("so_arm_description/urdf/so100.urdf", (), None),
    "so101": ("so_arm_description/urdf/so101.urdf", (), None),
    "double_pendulum": ("double_pendulum_description/urdf/double_pendulum.urdf", (), None),
}


def _pin():
    try:
        import pinocchio
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise ImportError(f"PinocchioRobot needs the Pinocchio library (package 'pin'): {_INSTALL}") from exc
    return pinocchio


def robots_dir() -> Path:
    """The ``robots`` data folder of the installed example-robot-data wheel.

    ``EXAMPLE_ROBOT_DATA_MODEL_DIR`` overrides it (a folder holding e.g.
    ``panda_description/``)."""
    env = os.environ.get("EXAMPLE_ROBOT_DATA_MODEL_DIR")
    if env:
        return Path(env)
    from importlib import metadata

    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise ImportError(f"robot names need the example-robot-data package: {_INSTALL} "
                          "(or pass the path of a URDF file)") from exc
    for rel in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        p = Path(dist.locate_file(rel))
        if p.is_dir():
            return p
    for f in dist.files or ():  # any other layout: find the folder above panda_description
        parts = Path(str(f)).parts
        if "robots" in parts and str(f).endswith(".urdf"):
            i = parts.index("robots")
            return Path(dist.locate_file(Path(*parts[: i + 1])))
    raise ImportError("example-robot-data is installed but its robots folder was not found; "
                      "set EXAMPLE_ROBOT_DATA_MODEL_DIR or pass a URDF path")


def available_robots() -> tuple:
    """Names accepted by :class:`PinocchioRobot` (fixed-base arms of example-robot-data)."""
    return tuple(ROBOTS)


def _resolve(robot) -> tuple:
    """-> (URDF path, default locked joints, home posture or None)."""
    if not isinstance(robot, (str, os.PathLike)):
        raise TypeError(f"robot must be a robot name or a URDF path, got {type(robot).__name__}")
    s = os.fspath(robot)
    if s in ROBOTS:
        rel, locked, home = ROBOTS[s]
        path = robots_dir() / rel
        if not path.is_file():
            raise FileNotFoundError(f"robot {s!r}: {path} is not installed (example-robot-data too old?)")
        return path, locked, home
    path = Path(s)
    if path.suffix.lower() in (".urdf", ".xml") or path.exists() or os.sep in s:
        if not path.is_file():
            raise FileNotFoundError(f"URDF file {s!r} does not exist")
        return path, (), None
    raise ValueError(f"unknown robot {s!r}; available: {', '.join(ROBOTS)} (or the path of a .urdf file)")


class PinocchioRobot(PlantBase):
    """A fixed-base robot from a URDF, as an Euler-Lagrange plant.

    robot         : a name from :func:`available_robots` (e.g. ``"panda"``) or a URDF path
    locked_joints : joint names held fixed (removed from the model), e.g. the Panda's
                    fingers; ``None`` = the robot's default (the Panda's two finger
                    joints, nothing for a URDF file)
    locked_positions : {joint name: position} for locked joints (default: neutral, 0)
    gravity       : gravity vector in the base frame [m/s^2], set explicitly
                    (default (0, 0, -9.81), whatever the URDF says)
    armature      : rotor inertia added to the diagonal of M [kg m^2 or kg], a scalar
                    or one per joint (the paper's J terms)
    mass_scale, inertia_scale : factors on every link mass and on every link's
                    rotational inertia about its centre of mass (1 = as in the URDF);
                    :meth:`nominal` is the usual way to set them

    Every moving joint left after locking must have one coordinate (revolute or
    prismatic); continuous and floating joints are refused.
    """

    def __init__(self, robot, *, locked_joints=None, locked_positions=None, gravity=(0.0, 0.0, -9.81),
                 armature=0.0, mass_scale=1.0, inertia_scale=1.0):
        pin = _pin()
        path, default_locked, home = _resolve(robot)
        self._robot = os.fspath(robot)
        self._path = path
        try:
            full = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on a bad URDF
            raise ValueError(f"URDF {str(path)!r} could not be parsed by Pinocchio: {exc}") from exc
        names = [full.names[i] for i in range(1, full.njoints)]
        locked = tuple(default_locked if locked_joints is None else
                       ((locked_joints,) if isinstance(locked_joints, str) else locked_joints))
        bad = [j for j in locked if j not in names]
        if bad:
            raise ValueError(f"locked_joints: no joint named {bad} in {path.name}; available joints: "
                             + ", ".join(names))
        lpos = dict(locked_positions or {})
        badp = [j for j in lpos if j not in locked]
        if badp:
            raise ValueError(f"locked_positions names {badp}, which are not in locked_joints {list(locked)}")
        q_lock = pin.neutral(full)
        for j, v in lpos.items():
            jm = full.joints[full.getJointId(j)]
            if jm.nq != 1:
                raise ValueError(f"locked_positions: joint {j!r} has {jm.nq} coordinates; only 1-coordinate joints")
            q_lock[jm.idx_q] = finite_float(f"locked_positions[{j!r}]", v)
        if locked:
            model = pin.buildReducedModel(full, [full.getJointId(j) for j in locked], q_lock)
        else:
            model = full
        odd = [model.names[i] for i in range(1, model.njoints) if model.joints[i].nq != 1
               or model.joints[i].nv != 1]
        if odd:
            raise ValueError(f"{path.name}: joints {odd} are not single-coordinate (revolute/prismatic) joints; "
                             "lock them or use a fixed-base URDF without continuous/floating joints")
        n = model.nv
        if n < 1:
            raise ValueError(f"{path.name} has no moving joint left after locking {list(locked)}")
        g = np.asarray(gravity, dtype=np.float64)
        if g.shape != (3,) or not np.isfinite(g).all():
            raise ValueError(f"gravity must be 3 finite numbers (base frame, m/s^2), got {gravity!r}")
        model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
        arm = vector("armature", armature, n, nonnegative=True)
        model.armature = arm.copy()
        ms = finite_float("mass_scale", mass_scale, positive=True)
        js = finite_float("inertia_scale", inertia_scale, positive=True)
        for i in range(1, model.njoints):
            Y = model.inertias[i]
            model.inertias[i] = pin.Inertia(Y.mass * ms, Y.lever.copy(), Y.inertia * js)
        self._model = model
        self._data = model.createData()  # Pinocchio's workspace; no state is kept between calls
        self._locked = locked
        self._lpos = {k: float(v) for k, v in lpos.items()}
        self._gravity = tuple(g.tolist())
        self._armature = tuple(arm.tolist())
        self._ms, self._js = ms, js
        self._home = None if home is None else np.asarray(home, dtype=np.float64)
        self.n_dof = n

    # --- description ------------------------------------------------------
    @property
    def model(self):
        """The Pinocchio model (a copy: the plant itself never changes)."""
        return self._model.copy()

    @property
    def joint_names(self) -> tuple:
        return tuple(self._model.names[i] for i in range(1, self._model.njoints))

    @property
    def locked_joints(self) -> tuple:
        return self._locked

    @property
    def armature(self) -> np.ndarray:
        return np.array(self._armature)

    @property
    def gravity_vector(self) -> np.ndarray:
        return np.array(self._gravity)

    @property
    def mass_scale(self) -> float:
        return self._ms

    @property
    def inertia_scale(self) -> float:
        return self._js

    @property
    def position_limits(self) -> tuple:
        return self._model.lowerPositionLimit.copy(), self._model.upperPositionLimit.copy()

    @property
    def effort_limits(self) -> np.ndarray:
        return self._model.effortLimit.copy()

    def total_mass(self) -> float:
        return float(sum(self._model.inertias[i].mass for i in range(1, self._model.njoints)))

    def home(self) -> np.ndarray:
        """A home posture: the named robot's usual one (the Panda's 'ready' pose), else
        the neutral configuration with any joint outside its limits moved to the
        middle of its range."""
        if self._home is not None and self._home.shape == (self.n_dof,):
            return self._home.copy()
        q = np.zeros(self.n_dof)
        lo, hi = self.position_limits
        for i in range(self.n_dof):
            if np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] < hi[i] and not lo[i] <= q[i] <= hi[i]:
                q[i] = 0.5 * (lo[i] + hi[i])
        return q

    def _kwargs(self):
        return dict(locked_joints=self._locked, locked_positions=self._lpos, gravity=self._gravity,
                    armature=self._armature, mass_scale=self._ms, inertia_scale=self._js)

    def nominal(self, mass_scale=0.9, inertia_scale=None, armature_scale=None) -> "PinocchioRobot":
        """The controller's model: this robot with link masses times ``mass_scale``,
        link rotational inertias times ``inertia_scale`` and armature times
        ``armature_scale`` (both default to ``mass_scale``, as the paper's nominal
        arm has masses and J scaled by the same 5/6). ``nominal(0.9)`` is a 10 %
        mass error."""
        ms = finite_float("mass_scale", mass_scale, positive=True)
        js = ms if inertia_scale is None else finite_float("inertia_scale", inertia_scale, positive=True)
        as_ = ms if armature_scale is None else finite_float("armature_scale", armature_scale, positive=True)
        kw = self._kwargs()
        kw.update(mass_scale=self._ms * ms, inertia_scale=self._js * js,
                  armature=tuple(np.multiply(self._armature, as_)))
        return PinocchioRobot(self._robot, **kw)

    def __repr__(self):
        parts = [repr(self._robot)]
        if self._locked:
            parts.append(f"locked_joints={list(self._locked)}")
        parts.append(f"gravity={self._gravity}")
        if any(self._armature):
            parts.append(f"armature={list(self._armature)}")
        if self._ms != 1.0 or self._js != 1.0:
            parts.append(f"mass_scale={self._ms:g}, inertia_scale={self._js:g}")
        return f"PinocchioRobot({', '.join(parts)})"

    def __eq__(self, other):
        return isinstance(other, PinocchioRobot) and (self._robot, self._kwargs()) == (other._robot, other._kwargs())

    def __hash__(self):
        return hash((self._robot, self._locked, self._gravity, self._armature, self._ms, self._js))

    # --- the compiled tree ---------------------------------------------------
    def tree_params(self) -> np.ndarray:
        """This robot as the compiled kinematic-tree plant's parameter array
        (:func:`fixedtime.plants.tree.tree_params`); a fresh copy."""
        if getattr(self, "_tree", None) is None:
            from .tree import tree_params

            self._tree = tree_params(self._model)
        return self._tree.copy()

    def kernel_spec(self):
        from ._compiled import PLANT_TREE

        return PLANT_TREE, self.tree_params()

    # --- the three pieces and the fast paths -------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        q = self._state("q", q)
        M = _pin().crba(self._model, self._data, q)
        return np.triu(M) + np.triu(M, 1).T  # crba may fill only the upper triangle

    def coriolis(self, q, dq) -> np.ndarray:
        q = self._state("q", q)
        dq = self._state("dq", dq)
        return _pin().computeCoriolisMatrix(self._model, self._data, q, dq).copy()

    def gravity(self, q) -> np.ndarray:
        q = self._state("q", q)
        return _pin().computeGeneralizedGravity(self._model, self._data, q).copy()

    def bias(self, q, dq) -> np.ndarray:
        """``C(q, dq) dq + G(q)`` by one recursive Newton-Euler pass at zero acceleration."""
        q = self._state("q", q)
        dq = self._state("dq", dq)
        return _pin().rnea(self._model, self._data, q, dq, np.zeros(self.n_dof)).copy()

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        q = self._state("q", q)
        dq = self._state("dq", dq)
        ddq = self._state("ddq", ddq)
        return _pin().rnea(self._model, self._data, q, dq, ddq).copy()

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """``M^-1 (tau - C dq - G)`` by the articulated-body algorithm (armature included)."""
        q = self._state("q", q)
        dq = self._state("dq", dq)
        tau = self._state("tau", tau)
        return _pin().aba(self._model, self._data, q, dq, tau).copy()


@dataclass(frozen=True)
class JointDisturbance(Disturbance):
    """d_i(t) = amplitude_i * s_i(t), with s_i the columns of the paper's (26) taken in
    turn: s_i = 2 sin t + 0.5 sin(200 pi t) for joints 1, 3, 5, ... and
    cos 2t + 0.5 sin(200 pi t) for joints 2, 4, ... [N m per unit amplitude].
    ``JointDisturbance((1, 1))`` is (26) itself."""

    amplitude: tuple

    def __post_init__(self):
        a = np.asarray(self.amplitude, dtype=np.float64).ravel()
        object.__setattr__(self, "amplitude", tuple(vector("amplitude", a, a.size).tolist()))

    @property
    def n_dof(self):
        return len(self.amplitude)

    def evaluate(self, t):
        t = np.asarray(t, dtype=np.float64)
        hf = 0.5 * np.sin(200.0 * np.pi * t)
        cols = [(2.0 * np.sin(t) if i % 2 == 0 else np.cos(2.0 * t)) + hf for i in range(self.n_dof)]
        return np.asarray(self.amplitude) * np.stack(cols, axis=-1)


#: M11 of the paper's true arm at q = 0 [kg m^2]: J1 + (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2.
PAPER_M11 = 6.0 + 2.4 * 1.0 + 1.8 * 0.64 + 2 * 1.8 * 0.8


def robot_disturbance(plant, scale=1.0, q=None) -> JointDisturbance:
    """The paper's disturbance (26) carried over to an n-joint robot at the same
    acceleration level.

    On the paper's arm, (26)'s 2 N m acts on M11(0) = 12.4 kg m^2: about 0.16 rad/s^2.
    Joint i of the robot gets the shape of (26) (:class:`JointDisturbance`) with amplitude
    ``scale * M_ii(q) / 12.4``, M_ii its own diagonal inertia at ``q`` (default: the home
    posture), so every joint sees the acceleration the paper's joint 1 sees. (The paper's
    2 N m on a Panda wrist of about 0.02 kg m^2 would be some 100 rad/s^2.)"""
    q = plant.home() if q is None else q
    s = finite_float("scale", scale, nonnegative=True)
    return JointDisturbance(tuple((s * np.diag(plant.mass_matrix(q)) / PAPER_M11).tolist()))


def acceleration_uncertainty(plant, model, q, disturbance=None) -> float:
    """Size of the lumped uncertainty the robust terms must dominate, in rad/s^2:
    ``||M0^-1 (G - G0)||_inf + ||M0^-1 d_peak||_inf`` at the posture ``q``, with G the
    true gravity, G0 and M0 the nominal model's and d_peak the per-joint peak of the
    disturbance over t in [0, 2 pi]. For the paper's arm at q = 0 with (26) it is
    0.57 + 0.20 = 0.77 rad/s^2 (:func:`paper_uncertainty`)."""
    q = np.asarray(q, dtype=np.float64)
    M0 = model.mass_matrix(q)
    u = np.abs(np.linalg.solve(M0, plant.gravity(q) - model.gravity(q))).max()
    if disturbance is not None:
        peak = np.abs(disturbance.evaluate(np.linspace(0.0, 2 * np.pi, 20001))).max(axis=0)
        u += np.abs(np.linalg.solve(M0, peak)).max()
    return float(u)


def paper_uncertainty() -> float:
    """:func:`acceleration_uncertainty` of the paper's Section 4 setup at q = 0."""
    from ..disturbances import PaperDisturbance
    from .twolink import TwoLinkArm

    return acceleration_uncertainty(TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal(), np.zeros(2),
                                    PaperDisturbance())


def robust_gain_scale(plant, model, disturbance=None, q=None) -> float:
    """kappa = (this robot's lumped uncertainty) / (the paper's), both in rad/s^2 and
    never below 1: how much larger the robust terms must be than the paper sized them."""
    q = plant.home() if q is None else q
    return max(1.0, acceleration_uncertainty(plant, model, q, disturbance) / paper_uncertainty())


def scaled_gain_settings(controller: str, kappa: float) -> dict:
    """Gain settings (for ``make_controller``) that scale the paper's robust terms by kappa.

    FTNSM: the reaching gains alpha3, alpha4, alpha5 (rad/s^2 per unit sigma) times kappa,
    and the leakage d1, d2 of (24) divided by kappa, since the adaptation settles at
    h1 = ||sigma|| / d1, h2 = ||sigma|| G / d2, so the robust bound h1 + h2 G it can hold at
    a given ||sigma|| scales as 1/d. ANFTSMC: its constant robust term xi times kappa. CTC
    has no robust term: nothing changes."""
    k = finite_float("kappa", kappa, positive=True)
    if controller == "ftnsm":
        return {"alpha3": 0.9 * k, "alpha4": 0.6 * k, "alpha5": 0.6 * k, "d1": 1.5 / k, "d2": 1.5 / k}
    if controller == "anftsmc":
        return {"xi": 0.5 * k}
    if controller == "ctc":
        return {}
    raise ValueError(f"controller must be one of ftnsm, anftsmc, ctc; got {controller!r}")


def robot_case(robot="panda", *, mass_error=0.1, amplitude=0.2, omega=1.0, disturbance_scale=1.0,
               locked_joints=None, armature=0.0):
    """The robot counterpart of :func:`fixedtime.paper.paper_case`: (plant, nominal model,
    reference, disturbance, q0, dq0).

    The true plant is the URDF robot; the controller's model has every link mass and
    inertia (and the armature) scaled by ``1 - mass_error``; the reference is a joint-space
    sinusoid of ``amplitude`` [rad] and ``omega`` [rad/s] around the home posture (phase 0,
    so q_d(0) = home but dq_d(0) != 0: the run starts with a velocity error); the
    disturbance is :func:`robot_disturbance` times ``disturbance_scale`` (0 = none);
    q0 = home, dq0 = 0."""
    from ..paper import PaperSetup
    from ..references import SinusoidReference

    me = finite_float("mass_error", mass_error)
    if not -1.0 < me < 1.0:
        raise ValueError(f"mass_error must be in (-1, 1) (0.1 = nominal masses 10 % low), got {me!r}")
    plant = robot if isinstance(robot, PinocchioRobot) else PinocchioRobot(
        robot, locked_joints=locked_joints, armature=armature)
    model = plant.nominal(1.0 - me)
    home = plant.home()
    ref = SinusoidReference(offset=tuple(home), amplitude=amplitude, omega=omega)
    ds = finite_float("disturbance_scale", disturbance_scale, nonnegative=True)
    if ds > 0:
        dist = robot_disturbance(plant, ds)
    else:
        from ..disturbances import ZeroDisturbance
        dist = ZeroDisturbance(plant.n_dof)
    return PaperSetup(plant=plant, model=model, reference=ref, disturbance=dist, q0=home, dq0=np.zeros(plant.n_dof))
