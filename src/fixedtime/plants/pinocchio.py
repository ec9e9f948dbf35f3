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

A URDF's numbers are checked before Pinocchio reads them (:func:`check_urdf_numbers`); a
link whose rotational inertia no body has is refused, or repaired with ``inertia="balance"``
or ``"from-geometry"``. Each file is read once per process while it stays the same
(:func:`load_urdf_cached`, the one cache of every command and study), and again when it
changes.

The robot counterpart of the paper's setup (disturbance, uncertainty, gain
scaling, :func:`~fixedtime.robots.robot_case`) is in :mod:`fixedtime.robots`.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import threading
import warnings
from collections import OrderedDict
from dataclasses import dataclass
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
#: What :class:`PinocchioRobot` does with a link whose rotational inertia no body can have
#: (a negative principal moment, or a principal moment larger than the sum of the other two):
#: ``"check"`` refuses the file, ``"balance"`` raises the offending principal moments until
#: the rules hold, ``"from-geometry"`` takes the inertia from the link's box, cylinder or
#: sphere and its mass (the counterparts of MuJoCo's compiler options ``balanceinertia`` and
#: ``inertiafromgeom``).
INERTIA_MODES = ("check", "balance", "from-geometry")

#: The round-off tolerance of the inertia rules, relative to the link's largest principal
#: moment. URDF exporters commonly print 6 significant digits (``%g``): rounding the numbers
#: of a body that sits on the boundary of the triangle inequality (a thin rod or a flat plate,
#: whose largest moment is exactly the sum of the other two) moves each moment by up to 5e-6
#: of itself, so the sum by up to about 1e-5 of the largest moment. A violation that small is
#: the file's rounding, not its physics. (None of the example-robot-data links violates the
#: rules by between 0 and 1e-3 of its largest moment: the verdicts there do not depend on
#: this choice.)
INERTIA_RTOL = 1e-5
#: ... and an absolute floor [kg m^2], for links whose inertia is zero written with round-off
#: residue (iCub writes 1e-35 to 1e-18): the same floor as the model check after Pinocchio
#: (:func:`fixedtime._validate.symmetric_psd`), a thousandth of the 1e-9 kg m^2 of a 1 g body
#: of 1 mm radius.
INERTIA_ATOL = 1e-12


class InertiaRepairWarning(UserWarning):
    """A URDF link's rotational inertia was repaired (``inertia="balance"`` or
    ``"from-geometry"``); the message names each link and its principal moments before and after."""


@dataclass(frozen=True)
class InertiaRepair:
    """One link whose rotational inertia was changed at load.

    link  : the URDF link's name
    rule  : ``"balance"``, ``"from-geometry (collision box)"`` (the shape used),
            ``"balance (no box, cylinder or sphere)"`` (from-geometry without a shape)
            or ``"round-off"`` (a violation within the tolerance, clipped)
    before, after : the principal moments [kg m^2], ascending
    """

    link: str
    rule: str
    before: tuple
    after: tuple

    def __str__(self):
        def f(m):
            return "(" + ", ".join(f"{x:.4g}" for x in m) + ")"

        return f"link {self.link!r} ({self.rule}): principal moments {f(self.before)} -> {f(self.after)} kg m^2"


def _inertia_mode(inertia) -> str:
    if inertia not in INERTIA_MODES:
        raise ValueError(f"inertia must be one of {', '.join(repr(m) for m in INERTIA_MODES)} (what to do with a "
                         f"link whose rotational inertia no body has), got {inertia!r}")
    return inertia


def _violation(lam) -> float:
    """How far the ascending principal moments ``lam`` are from a body's: the most negative
    moment, or the excess of the largest over the sum of the other two [kg m^2]; 0 if none."""
    return float(max(-lam[0], lam[2] - lam[0] - lam[1], 0.0))


def _tolerance(lam) -> float:
    return max(INERTIA_RTOL * float(np.abs(lam).max()), INERTIA_ATOL)


def _balanced(lam) -> np.ndarray:
    """The principal moments of MuJoCo's ``balanceinertia`` idea, kept as close to the file's
    as a raise allows: negative moments clipped to 0, then the two smaller moments each raised
    by half the excess of the largest over their sum (the largest moment, and the order, stay)."""
    out = np.maximum(np.asarray(lam, dtype=float), 0.0)
    excess = out[2] - out[0] - out[1]
    if excess > 0:
        out[0] += 0.5 * excess
        out[1] += 0.5 * excess
    return out


def _rpy(where, elem) -> np.ndarray:
    """The rotation of an element's ``<origin rpy=...>`` (URDF: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    o = None if elem is None else elem.find("origin")
    if o is None or "rpy" not in o.attrib:
        return np.eye(3)
    r, p, y = _numbers(f"{where} <origin>", "rpy", o.attrib["rpy"], 3)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _shape_inertia(where, link, mass):
    """(rotational inertia about the shape's centre in the link frame, 'collision box' ...) of
    the link's first box, cylinder or sphere (collision geometry before visual), as a uniform
    solid of ``mass``; None when the link has none."""
    for tag in ("collision", "visual"):
        for el in link.findall(tag):
            geom = el.find("geometry")
            for shape in (() if geom is None else geom):
                w = f"{where} <{tag}> <{shape.tag}>"
                if shape.tag == "box":
                    a, b, c = _numbers(w, "size", shape.get("size", ""), 3)
                    d = mass / 12.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
                elif shape.tag == "cylinder":  # its axis is the shape's z
                    (r,) = _numbers(w, "radius", shape.get("radius", ""), 1)
                    (ln,) = _numbers(w, "length", shape.get("length", ""), 1)
                    d = np.array([mass / 12.0 * (3 * r * r + ln * ln)] * 2 + [mass * r * r / 2.0])
                elif shape.tag == "sphere":
                    (r,) = _numbers(w, "radius", shape.get("radius", ""), 1)
                    d = np.full(3, 0.4 * mass * r * r)
                else:
                    continue
                R = _rpy(f"{where} <{tag}>", el)
                return R @ np.diag(d) @ R.T, f"{tag} {shape.tag}"
    return None


def _inertia_problem(where, shown, lam, tol) -> str:
    """The rule the principal moments ``lam`` break, in words (one clause of the error)."""
    moments = "[" + ", ".join(f"{x:.5g}" for x in lam) + "]"
    if lam[0] < -tol:
        return (f"{where}: the rotational inertia ({shown}) is not symmetric positive semi-definite (principal "
                f"moments {moments}: the smallest is below 0 by more than the round-off tolerance {tol:.2g} kg m^2, "
                "and no body has a negative moment of inertia)")
    return (f"{where}: the rotational inertia ({shown}) breaks the triangle inequality: its largest principal "
            f"moment {lam[2]:.6g} exceeds the sum of the other two ({lam[0]:.6g} + {lam[1]:.6g}) by more than the "
            f"round-off tolerance {tol:.2g} kg m^2, which no body's mass distribution gives")


#: the options that repair such a file, as the refusal names them (the command line writes
#: them as its ``--inertia`` flag)
_REPAIR_HINT = ("inertia='balance' raises the offending principal moments until a body has them; "
                "inertia='from-geometry' takes the inertia from the link's box, cylinder or sphere and its mass")


@dataclass(frozen=True)
class UrdfCheck:
    """What :func:`check_urdf_numbers` found: the inertia ``repairs`` made (empty when
    none) and ``xml``, the repaired URDF as text (None: the file is used as it is)."""

    repairs: tuple = ()
    xml: str | None = None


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


def check_urdf_numbers(path, *, inertia="check") -> UrdfCheck:
    """Refuse a URDF whose numbers describe no physical robot, before Pinocchio sees it
    (urdfdom drops an inertial element it cannot read, e.g. ``mass="nan"``, and the link
    would then load massless; Pinocchio itself throws on some indefinite inertias and
    loads others).

    Every link's inertial origin, mass and inertia and every joint's origin, axis and
    limits must be finite numbers; a mass must be >= 0; a rotational inertia must be
    positive semi-definite and its principal moments must meet the triangle inequality
    (each at most the sum of the other two), both to the round-off tolerance
    :data:`INERTIA_RTOL` of the link's largest moment (at least :data:`INERTIA_ATOL`);
    effort and velocity limits must be >= 0. The ValueError names the file, the link or
    joint, the attribute and its value.

    ``inertia`` (one of :data:`INERTIA_MODES`) decides what happens to an inertia that breaks
    the rules by more than the tolerance: ``"check"`` refuses it, naming the link, its
    principal moments, the rule and the options that repair it; ``"balance"`` clips negative
    principal moments to 0 and raises the two smaller ones by half the excess of the largest
    over their sum (the eigenvectors kept); ``"from-geometry"`` takes the inertia of a uniform
    solid of the link's mass shaped as its first box, cylinder or sphere (collision before
    visual, turned into the inertial frame; mass and centre of mass stay the file's), and
    balances a link that has no such shape. A violation within the tolerance is clipped
    the same way as balancing does, in every mode, and recorded as a ``"round-off"`` repair:
    the checks after the file is read allow less (Pinocchio refuses a negative diagonal
    entry, the model check 1e-12 kg m^2), and an inertia they accept is used as it is.
    Returns a :class:`UrdfCheck`."""
    import xml.etree.ElementTree as ET

    mode = _inertia_mode(inertia)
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
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    repairs, refused = [], []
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
        v = {k: _numbers(f"{where} <inertia>", k, i.attrib.get(k, "0"), 1)[0] for k in keys}
        I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                      [v["ixz"], v["iyz"], v["izz"]]])
        lam, vec = np.linalg.eigh(I)
        bad = _violation(lam)
        tol = _tolerance(lam)
        if bad <= 1e-12 * max(1.0, float(np.abs(lam).max())) and np.diag(I).min() >= 0.0:
            continue  # a body's inertia to the round-off the model checks allow (Pinocchio: a diagonal >= 0)
        new = None
        if bad <= tol:
            rule = "round-off"
        elif mode == "check":
            shown = " ".join(f"{k}={i.attrib.get(k, '0')}" for k in keys)
            refused.append((link.get("name"), _inertia_problem(where, shown, lam, tol)))
            continue
        elif mode == "from-geometry":
            shape = _shape_inertia(where, link, mass)
            if shape is None:
                rule = "balance (no box, cylinder or sphere)"
            else:
                Rin = _rpy(f"{where} <inertial>", inertial)
                new, rule = Rin.T @ shape[0] @ Rin, f"from-geometry ({shape[1]})"
        else:
            rule = "balance"
        if new is None:
            new = vec @ np.diag(_balanced(lam)) @ vec.T
        new = 0.5 * (new + new.T)
        for k, (r, c) in zip(keys, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
            i.set(k, repr(float(new[r, c])))
        repairs.append(InertiaRepair(link=str(link.get("name")), rule=rule, before=tuple(lam.tolist()),
                                     after=tuple(np.linalg.eigvalsh(new).tolist())))
    if refused:
        more = ""
        if len(refused) > 1:
            others = [n for n, _ in refused[1:]]
            shown = ", ".join(repr(n) for n in others[:8]) + (", ..." if len(others) > 8 else "")
            more = f"; {len(others)} more link{'s' if len(others) > 1 else ''} too ({shown})"
        raise ValueError(f"{refused[0][1]}{more}; {_REPAIR_HINT}")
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
    if not repairs:
        return UrdfCheck()
    return UrdfCheck(repairs=tuple(repairs), xml=ET.tostring(root, encoding="unicode"))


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


def _build_model(pin, path, xml=None):
    """``pin.buildModelFromUrdf`` (or ``pin.buildModelFromXML`` of ``xml``, the file as
    repaired) with urdfdom's messages in the one error: a URDF it reports an error for (a link
    it dropped) is refused rather than loaded without that part."""
    said: list = []
    try:
        with _captured_stderr(said):
            full = pin.buildModelFromUrdf(str(path)) if xml is None else pin.buildModelFromXML(xml)
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on a bad URDF
        extra = f" (the URDF parser said: {' '.join(said)})" if said else ""
        raise ValueError(f"URDF {str(path)!r} could not be parsed by Pinocchio: {exc}{extra}") from None
    errors = [ln for ln in said if ln.lower().startswith("error")]
    if errors:
        raise ValueError(f"URDF {str(path)!r}: the URDF parser reported errors, so the model would miss "
                         f"what it skipped: {' '.join(said)}")
    if said:
        warnings.warn(f"URDF {str(path)!r}: {' '.join(said)}", stacklevel=5)
    return full


# ---- each URDF file read once per process, and again when it changes -----------------------------
@dataclass(frozen=True)
class LoadedUrdf:
    """One URDF file as read by :func:`load_urdf_cached`.

    path    : the resolved path of the file
    stamp   : (st_mtime_ns, st_size, st_ino) of the file when it was read
    inertia : the inertia mode it was read with (:data:`INERTIA_MODES`)
    model   : the full Pinocchio model (nothing locked). Shared by every robot built from
              this entry: it is never changed; :class:`PinocchioRobot` works on a copy
    repairs : the :class:`InertiaRepair` of each link whose inertia was changed at load
    """

    path: Path
    stamp: tuple
    inertia: str
    model: object
    repairs: tuple = ()


#: how many URDF files (path, contents and inertia mode) one process keeps read
URDF_CACHE_SIZE = 4
_URDF_CACHE: OrderedDict = OrderedDict()
_URDF_LOCK = threading.Lock()
_URDF_COUNTS = {"reads": 0, "hits": 0}


def _stamp(path: Path) -> tuple:
    """What tells one version of a file from another: its modification time, size and inode
    (a file replaced by a rename, as editors save, is another inode)."""
    st = path.stat()
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def _read_urdf(path: Path, inertia: str) -> tuple:
    """Check the file's numbers (repairing inertias as ``inertia`` says) and build the
    Pinocchio model: (model, repairs). The one place a URDF file is read."""
    pin = _pin()
    checked = check_urdf_numbers(path, inertia=inertia)  # before Pinocchio: urdfdom drops what it cannot read
    repairs = tuple(getattr(checked, "repairs", ()) or ())
    full = _build_model(pin, path, getattr(checked, "xml", None))
    told = [r for r in repairs if r.rule != "round-off"]
    # a pool's worker reads the file again: the process that started the work has said it already
    if told and multiprocessing.parent_process() is None:
        warnings.warn(f"{path.name}: inertia={inertia!r} repaired {len(told)} link{'s' if len(told) > 1 else ''} "
                      "whose rotational inertia no body has: " + "; ".join(str(r) for r in told),
                      InertiaRepairWarning, stacklevel=4)
    return full, repairs


def load_urdf_cached(path, *, inertia="check") -> LoadedUrdf:
    """The URDF file at ``path`` read, checked (:func:`check_urdf_numbers`) and built into a
    Pinocchio model: once per process while the file stays the same.

    The key is (resolved path, st_mtime_ns, st_size, st_ino, ``inertia``): a file rewritten in
    place (another size or modification time) or replaced (another inode) is read again, and
    the entry of its older version is dropped. (A rewrite that keeps the size within the file
    system's timestamp granularity, a few milliseconds on some, is not seen.) At most
    :data:`URDF_CACHE_SIZE` entries are kept (least recently used first out). Every
    :class:`PinocchioRobot` of a file comes from here (so every command and study:
    ``simulate``, ``explore``, ``tune``, ``robustness``, ``certify``), and each worker process
    of a pool reads a file at most once. A file that is refused is not kept: it is read, and
    refused, again."""
    mode = _inertia_mode(inertia)
    p = Path(os.fspath(path)).resolve()
    try:
        stamp = _stamp(p)
    except OSError as exc:
        raise FileNotFoundError(f"URDF {os.fspath(path)!r} cannot be read: {exc.strerror or exc}") from None
    key = (str(p), stamp, mode)
    with _URDF_LOCK:
        hit = _URDF_CACHE.get(key)
        if hit is not None:
            _URDF_CACHE.move_to_end(key)
            _URDF_COUNTS["hits"] += 1
            return hit
        _URDF_COUNTS["reads"] += 1
    model, repairs = _read_urdf(p, mode)
    loaded = LoadedUrdf(path=p, stamp=stamp, inertia=mode, model=model, repairs=repairs)
    try:
        unchanged = _stamp(p) == stamp
    except OSError:
        unchanged = False
    if unchanged:  # a file rewritten while it was read is not kept under the old stamp
        with _URDF_LOCK:
            for k in [k for k in _URDF_CACHE if k[0] == key[0] and k[2] == mode]:
                del _URDF_CACHE[k]  # an older version of the same file
            _URDF_CACHE[key] = loaded
            while len(_URDF_CACHE) > URDF_CACHE_SIZE:
                _URDF_CACHE.popitem(last=False)
    return loaded


def clear_urdf_cache():
    """Forget every URDF file :func:`load_urdf_cached` has read in this process."""
    with _URDF_LOCK:
        _URDF_CACHE.clear()


def urdf_cache_info() -> dict:
    """This process's URDF reads so far: ``reads`` (files read and built, refused ones
    included), ``hits`` (loads answered from the cache) and ``files`` (the resolved paths kept
    now, least recently used first)."""
    with _URDF_LOCK:
        return dict(_URDF_COUNTS, files=[k[0] for k in _URDF_CACHE])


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
    inertia       : what to do with a link whose rotational inertia no body has (a
                    negative principal moment, or one above the sum of the other two):
                    ``"check"`` (default) refuses the file naming the link, ``"balance"``
                    raises the offending principal moments, ``"from-geometry"`` takes the
                    inertia from the link's box, cylinder or sphere and its mass
                    (:func:`check_urdf_numbers`); :attr:`inertia_repairs` lists what changed

    The file is read through :func:`load_urdf_cached`: once per process while it stays the
    same, again when it changes.

    Every moving joint left after locking must be revolute, prismatic or continuous
    (an unbounded revolute joint); floating, planar and spherical joints are refused.
    A continuous joint's state is its angle, like a revolute one's (Pinocchio's own
    configuration holds (cos, sin) for it: :meth:`configuration`), with no position limits.
    """

    def __init__(self, robot, *, locked_joints=None, locked_positions=None, gravity=(0.0, 0.0, -9.81),
                 armature=0.0, mass_scale=1.0, inertia_scale=1.0, inertia="check"):
        _pin()
        path, default_locked, home = _resolve(robot)
        _inertia_mode(inertia)
        src = load_urdf_cached(path, inertia=inertia)
        self._setup(os.fspath(robot), path, src, home, default_locked if locked_joints is None else locked_joints,
                    locked_positions, gravity, armature, mass_scale, inertia_scale)

    def _setup(self, robot, path, src, home, locked_joints, locked_positions, gravity, armature, mass_scale,
               inertia_scale):
        """Build this robot from ``src`` (a :class:`LoadedUrdf`, whose model is copied, never changed)."""
        pin = _pin()
        self._robot = robot
        self._path = path
        self._src = src
        self._inertia = src.inertia
        self._repairs = tuple(src.repairs)
        full = src.model
        names = [full.names[i] for i in range(1, full.njoints)]
        locked = tuple((locked_joints,) if isinstance(locked_joints, str) else locked_joints)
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
            model = full.copy()  # the cached model is shared: this robot changes its own copy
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
    def inertia(self) -> str:
        """The inertia mode the URDF was read with (``"check"``, ``"balance"``, ``"from-geometry"``)."""
        return self._inertia

    @property
    def inertia_repairs(self) -> tuple:
        """The :class:`InertiaRepair` of each URDF link whose rotational inertia was changed at
        load (the option's repairs, and round-off clips within the tolerance); () when none."""
        return self._repairs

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
                    armature=self._armature, mass_scale=self._ms, inertia_scale=self._js, inertia=self.inertia)

    def _source(self) -> LoadedUrdf:
        """The read file this robot was built from (read again through the cache after
        unpickling, where it is not carried)."""
        if getattr(self, "_src", None) is None:
            self._src = load_urdf_cached(self._path, inertia=self._inertia)
        return self._src

    def __getstate__(self):
        # a robot sent to a worker process carries its own model, not the file's full one too
        state = dict(self.__dict__)
        state["_src"] = None
        return state

    def scaled(self, mass=1.0, inertia=None, armature=None) -> "PinocchioRobot":
        """A copy with every link mass times ``mass``, every link's rotational
        inertia times ``inertia`` and the armature times ``armature`` (both
        default to ``mass``, as the paper's nominal arm has masses and J scaled
        by the same 5/6). The same meaning as :meth:`TwoLinkArm.scaled`."""
        ms = finite_float("mass factor", mass, positive=True)
        js = ms if inertia is None else finite_float("inertia factor", inertia, positive=True)
        as_ = ms if armature is None else finite_float("armature factor", armature, positive=True)
        new = PinocchioRobot.__new__(PinocchioRobot)
        # from the same read file as this robot (not the file again: it may have changed since)
        new._setup(self._robot, self._path, self._source(), self._home, self._locked, self._lpos, self._gravity,
                   tuple(np.multiply(self._armature, as_)), self._ms * ms, self._js * js)
        return new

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
        if self.inertia != "check":
            parts.append(f"inertia={self.inertia!r}")
        return f"PinocchioRobot({', '.join(parts)})"

    def __eq__(self, other):
        return isinstance(other, PinocchioRobot) and (self._robot, self._kwargs()) == (other._robot, other._kwargs())

    def __hash__(self):
        return hash((self._robot, self._locked, self._gravity, self._armature, self._ms, self._js, self.inertia))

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

