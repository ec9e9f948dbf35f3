"""Robots described by a URDF, through Pinocchio (optional extra ``fixedtime[robots]``).

``PinocchioRobot("panda", locked_joints=[...])`` or ``PinocchioRobot("my_arm.urdf")``
is a plant like :class:`~fixedtime.plants.TwoLinkArm`: it exposes ``mass_matrix``
(``pin.crba``), ``coriolis`` (``pin.computeCoriolisMatrix``, the Christoffel-consistent
matrix, so dM/dt - 2C is skew-symmetric), ``gravity`` (``pin.computeGeneralizedGravity``),
``bias`` (``pin.rnea`` at zero acceleration) and ``forward_dynamics`` (``pin.aba``).
Continuous (unbounded revolute) joints are revolute joints whose state is the angle:
``q`` holds one angle per joint, which :meth:`PinocchioRobot.configuration` turns into
Pinocchio's (cos, sin) pair wherever Pinocchio is called, and they have no position
limits. Its ``kernel_spec`` is the compiled kinematic-tree family (:mod:`fixedtime.plants.tree`,
parameters from :meth:`PinocchioRobot.tree_params`), so :func:`fixedtime.simulate` runs
it in the compiled loop; Pinocchio stays the reference the tree is tested against.

The paper's split between the simulated ("true") plant and the controller's nominal
model carries over through :meth:`PinocchioRobot.nominal` (or :meth:`PinocchioRobot.scaled`), which scales every link mass,
every link's rotational inertia and the joint armature (the analogue of the paper's
rotor inertias J1, J2): the paper's nominal arm is its true arm scaled by 5/6.

Robot names are looked up among the URDFs installed by the ``example-robot-data``
wheel (under its ``share/example-robot-data/robots`` data folder). The separate
``example-robot-data-loaders`` package pins an older data release, so it is not used:
nothing is downloaded.

The robot counterpart of the paper's setup (disturbance, uncertainty, gain
scaling, :func:`~fixedtime.robots.robot_case`) is in :mod:`fixedtime.robots`.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

import numpy as np

from .._validate import finite_float, symmetric_psd, vector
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
    # Kinova Jaco 2 (j2s6s200): joints 1, 4 and 6 are continuous
    "kinova": ("kinova_description/robots/kinova.urdf", (), None),
}


#: Pinocchio's continuous joints: two coordinates (cos, sin) for one velocity
CONTINUOUS_JOINTS = frozenset({"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ",
                               "JointModelRevoluteUnboundedUnaligned"})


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
    if not s.strip():
        raise ValueError(f"robot must be a robot name ({', '.join(ROBOTS)}) or a URDF path, got {s!r}")
    if s in ROBOTS:
        rel, locked, home = ROBOTS[s]
        path = robots_dir() / rel
        if not path.is_file():
            raise FileNotFoundError(f"robot {s!r}: {path} is not installed (example-robot-data too old?)")
        return path, locked, home
    path = Path(s)
    if path.suffix.lower() in (".urdf", ".xml") or path.exists() or os.sep in s:
        if not path.is_file():
            what = "is a folder, not a URDF file" if path.is_dir() else "does not exist"
            raise FileNotFoundError(f"URDF file {s!r} {what}")
        return path, (), None
    raise ValueError(f"unknown robot {s!r}; available: {', '.join(ROBOTS)} (or the path of a .urdf file)")



# ---- the URDF's numbers, checked before Pinocchio reads them ------------------------------------
def _numbers(where, attr, text, count):
    """The ``count`` numbers of an attribute (``"0 0.1 0"``), each finite; a ValueError naming
    ``where`` (the link or joint and its element) and the text otherwise."""
    parts = str(text).split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = None
    if vals is None or len(vals) != count:
        raise ValueError(f"{where}: {attr}={text!r} is not {count} number{'s' if count > 1 else ''}")
    bad = [v for v in vals if not math.isfinite(v)]
    if bad:
        raise ValueError(f"{where}: {attr}={text!r} is not finite")
    return vals


def _origin(where, elem):
    o = elem.find("origin")
    if o is not None:
        for attr in ("xyz", "rpy"):
            if attr in o.attrib:
                _numbers(f"{where} <origin>", attr, o.attrib[attr], 3)


def check_urdf_numbers(path):
    """Refuse a URDF whose numbers describe no physical robot, before Pinocchio sees it
    (urdfdom drops an inertial element it cannot read, e.g. ``mass="nan"``, and the link
    would then load massless; Pinocchio itself throws on an indefinite inertia).

    Every link's inertial origin, mass and inertia and every joint's origin, axis and
    limits must be finite numbers; a mass must be >= 0; a rotational inertia must be
    positive semi-definite and its principal moments must meet the triangle inequality
    (each at most the sum of the other two); effort and velocity limits must be >= 0.
    The ValueError names the file, the link or joint, the attribute and its value."""
    import xml.etree.ElementTree as ET

    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"URDF {str(path)!r} could not be parsed: not well-formed XML ({exc})") from None
    except OSError as exc:
        raise FileNotFoundError(f"URDF {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    if root.tag != "robot":
        raise ValueError(f"URDF {str(path)!r}: the root element is <{root.tag}>, not <robot>")
    name = path.name
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        where = f"{name}: link {link.get('name')!r}"
        _origin(f"{where} <inertial>", inertial)
        m = inertial.find("mass")
        if m is None or "value" not in m.attrib:
            raise ValueError(f"{where}: <inertial> has no <mass value=...>")
        (mass,) = _numbers(f"{where} <mass>", "value", m.attrib["value"], 1)
        if mass < 0:
            raise ValueError(f"{where}: negative mass {mass!r} kg (value={m.attrib['value']!r}; a mass must be >= 0)")
        i = inertial.find("inertia")
        if i is None:
            continue
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        v = {k: _numbers(f"{where} <inertia>", k, i.attrib.get(k, "0"), 1)[0] for k in keys}
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                      [v["ixz"], v["iyz"], v["izz"]]])
        shown = " ".join(f"{k}={i.attrib.get(k, '0')}" for k in keys)
        lam = np.linalg.eigvalsh(I)
        tol = 1e-9 * max(float(np.abs(I).max()), 1e-300)
        if lam.min() < -tol:
            raise ValueError(f"{where}: the rotational inertia ({shown}) is not symmetric positive semi-definite "
                             f"(principal moments {np.round(lam, 12).tolist()})")
        if lam[2] > lam[0] + lam[1] + tol:
            raise ValueError(f"{where}: the rotational inertia ({shown}) breaks the triangle inequality: its "
                             f"largest principal moment {lam[2]:.6g} exceeds the sum of the other two "
                             f"({lam[0]:.6g} + {lam[1]:.6g}), which no body's mass distribution gives")
    for joint in root.iter("joint"):
        where = f"{name}: joint {joint.get('name')!r}"
        _origin(where, joint)
        axis = joint.find("axis")
        if axis is not None and "xyz" in axis.attrib:
            _numbers(f"{where} <axis>", "xyz", axis.attrib["xyz"], 3)
        limit = joint.find("limit")
        if limit is not None:
            for k in ("lower", "upper", "effort", "velocity"):
                if k in limit.attrib:
                    (x,) = _numbers(f"{where} <limit>", k, limit.attrib[k], 1)
                    if k in ("effort", "velocity") and x < 0:
                        raise ValueError(f"{where} <limit>: {k}={limit.attrib[k]!r} is negative")


@contextlib.contextmanager
def _captured_stderr(lines: list):
    """Collect what C++ code writes to file descriptor 2 (urdfdom's ``Error:`` lines)
    into ``lines`` instead of the terminal."""
    import sys
    import tempfile

    with contextlib.suppress(Exception):
        sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no stderr at all: nothing to capture
        yield
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            lines.extend(ln.strip() for ln in tmp.read().decode("utf-8", "replace").splitlines() if ln.strip())


def _build_model(pin, path):
    """``pin.buildModelFromUrdf`` with urdfdom's messages in the one error: a URDF it reports
    an error for (a link it dropped) is refused rather than loaded without that part."""
    said: list = []
    try:
        with _captured_stderr(said):
            full = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on a bad URDF
        extra = f" (the URDF parser said: {' '.join(said)})" if said else ""
        raise ValueError(f"URDF {str(path)!r} could not be parsed by Pinocchio: {exc}{extra}") from None
    errors = [ln for ln in said if ln.lower().startswith("error")]
    if errors:
        raise ValueError(f"URDF {str(path)!r}: the URDF parser reported errors, so the model would miss "
                         f"what it skipped: {' '.join(said)}")
    if said:
        import warnings

        warnings.warn(f"URDF {str(path)!r}: {' '.join(said)}", stacklevel=3)
    return full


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

    Every moving joint left after locking must be revolute, prismatic or continuous
    (an unbounded revolute joint); floating, planar and spherical joints are refused.
    A continuous joint's state is its angle, like a revolute one's (Pinocchio's own
    configuration holds (cos, sin) for it: :meth:`configuration`), with no position limits.
    """

    def __init__(self, robot, *, locked_joints=None, locked_positions=None, gravity=(0.0, 0.0, -9.81),
                 armature=0.0, mass_scale=1.0, inertia_scale=1.0):
        pin = _pin()
        path, default_locked, home = _resolve(robot)
        self._robot = os.fspath(robot)
        self._path = path
        check_urdf_numbers(path)  # before Pinocchio: urdfdom drops a link it cannot read and goes on
        full = _build_model(pin, path)
        names = [full.names[i] for i in range(1, full.njoints)]
        locked = tuple(default_locked if locked_joints is None else
                       ((locked_joints,) if isinstance(locked_joints, str) else locked_joints))
        twice = sorted({j for j in locked if locked.count(j) > 1})
        if twice:
            raise ValueError(f"locked_joints names {twice} more than once; name each joint to lock once")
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
            x = finite_float(f"locked_positions[{j!r}]", v)
            if jm.shortname() in CONTINUOUS_JOINTS:  # an angle, as Pinocchio's (cos, sin)
                q_lock[jm.idx_q:jm.idx_q + 2] = (math.cos(x), math.sin(x))
            elif jm.nq == 1:
                q_lock[jm.idx_q] = x
            else:
                raise ValueError(f"locked_positions: joint {j!r} has {jm.nq} coordinates; only revolute, "
                                 "prismatic and continuous joints take a position")
        if locked:
            model = pin.buildReducedModel(full, [full.getJointId(j) for j in locked], q_lock)
        else:
            model = full
        odd = [f"{model.names[i]} ({model.joints[i].shortname()})" for i in range(1, model.njoints)
               if model.joints[i].nv != 1
               or (model.joints[i].nq != 1 and model.joints[i].shortname() not in CONTINUOUS_JOINTS)]
        if odd:
            raise ValueError(f"{path.name}: joints {odd} are not one-degree-of-freedom joints (revolute, "
                             "prismatic or continuous); lock them or use a fixed-base URDF without "
                             "floating, planar or spherical joints")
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
        # per joint (velocity order): where its coordinates start in Pinocchio's q, and
        # whether it is continuous ((cos, sin) there, no limits)
        self._idx_q = tuple(model.joints[i].idx_q for i in range(1, model.njoints))
        self._continuous = tuple(model.joints[i].shortname() in CONTINUOUS_JOINTS for i in range(1, model.njoints))
        self._locked = locked
        self._lpos = {k: float(v) for k, v in lpos.items()}
        self._gravity = tuple(g.tolist())
        self._armature = tuple(arm.tolist())
        self._ms, self._js = ms, js
        self._home = None if home is None else np.asarray(home, dtype=np.float64)
        self.n_dof = n
        self._check_physical(path.name)

    def _check_physical(self, where):
        """Refuse a model no simulation could run: a non-finite mass, centre of mass, inertia
        or joint placement, a negative mass, a rotational inertia that is not symmetric
        positive semi-definite, or a mass matrix that is not positive definite at the home
        posture (a joint that moves no mass, e.g. a zero axis or massless links)."""
        pin = _pin()
        m = self._model
        for i in range(1, m.njoints):
            name = m.names[i]
            Y = m.inertias[i]
            X = m.jointPlacements[i]
            I = np.asarray(Y.inertia, dtype=float)
            vals = np.concatenate([[Y.mass], np.asarray(Y.lever, float), I.ravel(),
                                   np.asarray(X.translation, float), np.asarray(X.rotation, float).ravel()])
            if not np.isfinite(vals).all():
                raise ValueError(f"{where}: the body of joint {name!r} has a non-finite mass, centre of mass, "
                                 f"inertia or placement (mass {Y.mass!r}, com {np.asarray(Y.lever).tolist()})")
            if Y.mass < 0.0:
                raise ValueError(f"{where}: the body of joint {name!r} has a negative mass ({Y.mass!r} kg)")
            if not symmetric_psd(I):
                raise ValueError(f"{where}: the body of joint {name!r} has a rotational inertia that is not "
                                 f"symmetric positive semi-definite: {I.tolist()}")
        q = self.home()
        M = np.asarray(pin.crba(m, self._data, self.configuration(q)), dtype=float)
        M = np.triu(M) + np.triu(M, 1).T
        try:
            np.linalg.cholesky(M)
        except np.linalg.LinAlgError:
            diag = np.diag(M)
            dead = [self.joint_names[i] for i in range(self.n_dof) if not diag[i] > 1e-12 * max(1.0, diag.max())]
            why = (f"joints {dead} move no mass or inertia" if dead
                   else "the links' inertias are degenerate")
            raise ValueError(f"{where}: the mass matrix at the home posture {np.round(q, 6).tolist()} is not "
                             f"positive definite ({why}: a zero joint axis or massless links); give the bodies "
                             "mass and inertia, or an armature") from None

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
    def continuous_joints(self) -> tuple:
        """Names of the continuous (unbounded revolute) joints."""
        return tuple(name for name, c in zip(self.joint_names, self._continuous) if c)

    @property
    def position_limits(self) -> tuple:
        """(lower, upper) per joint; -inf, inf for a continuous joint."""
        lo_pin, hi_pin = self._model.lowerPositionLimit, self._model.upperPositionLimit
        lo = np.array([-np.inf if c else lo_pin[k] for k, c in zip(self._idx_q, self._continuous)])
        hi = np.array([np.inf if c else hi_pin[k] for k, c in zip(self._idx_q, self._continuous)])
        return lo, hi

    def configuration(self, q) -> np.ndarray:
        """Pinocchio's configuration vector of the joint angles/positions ``q`` (one per
        joint): a continuous joint's angle becomes its (cos, sin) pair, every other
        coordinate is copied. ``q`` itself when the robot has no continuous joint."""
        q = self._state("q", q)
        if not any(self._continuous):
            return q
        out = np.empty(self._model.nq)
        for x, k, c in zip(q, self._idx_q, self._continuous):
            if c:
                out[k] = math.cos(x)
                out[k + 1] = math.sin(x)
            else:
                out[k] = x
        return out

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

    def scaled(self, mass=1.0, inertia=None, armature=None) -> "PinocchioRobot":
        """A copy with every link mass times ``mass``, every link's rotational
        inertia times ``inertia`` and the armature times ``armature`` (both
        default to ``mass``, as the paper's nominal arm has masses and J scaled
        by the same 5/6). The same meaning as :meth:`TwoLinkArm.scaled`."""
        ms = finite_float("mass factor", mass, positive=True)
        js = ms if inertia is None else finite_float("inertia factor", inertia, positive=True)
        as_ = ms if armature is None else finite_float("armature factor", armature, positive=True)
        kw = self._kwargs()
        kw.update(mass_scale=self._ms * ms, inertia_scale=self._js * js,
                  armature=tuple(np.multiply(self._armature, as_)))
        return PinocchioRobot(self._robot, **kw)

    def nominal(self, mass_scale=0.9, inertia_scale=None, armature_scale=None) -> "PinocchioRobot":
        """The controller's model: :meth:`scaled` with its defaults for a model,
        ``nominal(0.9)`` being a 10 % mass error."""
        ms = finite_float("mass_scale", mass_scale, positive=True)
        js = None if inertia_scale is None else finite_float("inertia_scale", inertia_scale, positive=True)
        as_ = None if armature_scale is None else finite_float("armature_scale", armature_scale, positive=True)
        return self.scaled(ms, js, as_)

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
        q = self.configuration(q)
        M = _pin().crba(self._model, self._data, q)
        return np.triu(M) + np.triu(M, 1).T  # crba may fill only the upper triangle

    def coriolis(self, q, dq) -> np.ndarray:
        q = self.configuration(q)
        dq = self._state("dq", dq)
        return _pin().computeCoriolisMatrix(self._model, self._data, q, dq).copy()

    def gravity(self, q) -> np.ndarray:
        q = self.configuration(q)
        return _pin().computeGeneralizedGravity(self._model, self._data, q).copy()

    def bias(self, q, dq) -> np.ndarray:
        """``C(q, dq) dq + G(q)`` by one recursive Newton-Euler pass at zero acceleration."""
        q = self.configuration(q)
        dq = self._state("dq", dq)
        return _pin().rnea(self._model, self._data, q, dq, np.zeros(self.n_dof)).copy()

    def inverse_dynamics(self, q, dq, ddq) -> np.ndarray:
        q = self.configuration(q)
        dq = self._state("dq", dq)
        ddq = self._state("ddq", ddq)
        return _pin().rnea(self._model, self._data, q, dq, ddq).copy()

    def forward_dynamics(self, q, dq, tau) -> np.ndarray:
        """``M^-1 (tau - C dq - G)`` by the articulated-body algorithm (armature included)."""
        q = self.configuration(q)
        dq = self._state("dq", dq)
        tau = self._state("tau", tau)
        return _pin().aba(self._model, self._data, q, dq, tau).copy()

