"""The control laws as dependency-free C99, for real-time loops.

The C library lives in the package folder ``fixedtime/c`` (``ft.h`` is its
API): one step function per controller (``ft_ftnsm_step``, ``ft_anftsmc_step``,
``ft_ctc_step``) that computes the torque from the measured state, the
reference and the caller's nominal model, saturates it and advances the
adaptive state by forward Euler over the control period, as
:class:`fixedtime.RealTimeController` does. Every option value is there,
the FTNSM's ``discretization="implicit"`` included.

* :func:`export_c` writes the sources, a header ``ft_export.h`` with a
  controller's gains and options as const initialisers, a Makefile, a
  CMakeLists.txt and a standalone example of the paper's closed loop
  (``fixedtime export-c`` on the command line).
* :class:`CController` compiles the library with the system C compiler and
  calls its step through ctypes (used by the tests to compare with Python).
* :func:`bench_c_step` times the exported step in a C loop and returns the
  median nanoseconds per step.

The number of joints is a compile-time constant of the C code (``FT_NDOF``);
the export is for the paper's two-joint arm.
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ._io import check_output, staged_folder, write_text
from .controllers.anftsmc import ANFTSMC
from .controllers.base import ControllerBase
from .controllers.ctc import ComputedTorque
from .controllers.ftnsm import AdaptiveFTNSM

#: the folder of the shipped C sources
C_DIR = Path(__file__).resolve().parent / "c"
#: the library's sources (copied by the export)
LIBRARY_SOURCES = ("ft_ftnsm.c", "ft_anftsmc.c", "ft_ctc.c", "ft_twolink.c")
LIBRARY_HEADERS = ("ft.h", "ft_math.h", "ft_twolink.h")
#: everything the export copies besides the generated ft_export.h
SHIPPED_FILES = LIBRARY_HEADERS + LIBRARY_SOURCES + ("example.c", "ft_bench.c", "Makefile", "CMakeLists.txt")
#: the flags the sources must compile cleanly with
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
#: flags for the builds of this module (no fused multiply-add: the same roundings as Python)
BUILD_FLAGS = ("-std=c99", "-O2", "-ffp-contract=off")

N_DOF = 2
EXPORT_PERIOD = 1e-3
#: return codes of the C step functions (ft.h)
C_OK, C_NONFINITE, C_BAD_OPTION = 0, 3, 4

_C_NAMES = {"ftnsm": AdaptiveFTNSM, "anftsmc": ANFTSMC, "ctc": ComputedTorque}
# the order of the option fields in the C options structs (ft.h)
_C_OPTION_FIELDS = {
    "ftnsm": ("j_coeff", "sbar_switch", "theta_switch", "phi_switch", "uv", "second_exponent", "surface"),
    "anftsmc": ("sign_convention",),
    "ctc": ("form",),
}
#: options after h0 in the FTNSM options struct (appended there, as in the Python option list)
_C_OPTION_FIELDS_AFTER_H0 = {"ftnsm": ("discretization",)}
#: options of the Python laws that the C code does not have (none at present:
#: every option value of every controller is exported)
PYTHON_ONLY_OPTIONS: dict = {}
_ANTI_WINDUP = ("none", "freeze")


# ---- the controller as C fields ------------------------------------------------------

@dataclass(frozen=True)
class CField:
    """One member of a C gains/options struct: name, kind ('double', 'int',
    'array', 'enum') and value (a float, an int, a tuple of floats, or the
    option's string value)."""

    name: str
    kind: str
    value: object


def _name_of(controller) -> str:
    if not isinstance(controller, ControllerBase) or controller.name not in _C_NAMES:
        raise TypeError(f"controller must be a fixedtime controller ({', '.join(_C_NAMES)}), "
                        f"got {type(controller).__name__}")
    if controller.n_dof != N_DOF:
        raise ValueError(f"the C export is for {N_DOF}-joint controllers (the paper's arm); "
                         f"this one has {controller.n_dof} joints")
    return controller.name


def gain_fields(controller) -> list[CField]:
    """The members of the controller's C gains struct, in struct order."""
    name = _name_of(controller)
    g = controller.gains
    n = N_DOF
    if name == "ftnsm":
        out = [CField(k, "double", float(getattr(g, k))) for k in ("Lambda_a", "Lambda_b", "Lambda_c")]
        out += [CField(k, "int", int(getattr(g, k))) for k in ("Theta1", "Theta2", "Theta3", "Theta4")]
        out += [CField(k, "array", tuple(g.per_joint(k, n).tolist())) for k in ("a1", "a2")]
        out.append(CField("Delta", "array", tuple(g.per_joint("Delta", n).tolist())))
        out += [CField(k, "int", int(getattr(g, k))) for k in ("phi1", "phi2")]
        out += [CField(k, "double", float(getattr(g, k)))
                for k in ("varphi", "Psi", "nu", "mu", "alpha3", "alpha4", "alpha5", "Gamma",
                          "ell1", "ell2", "d1", "d2", "sbar_tol")]
        return out
    if name == "anftsmc":
        from ._validate import vector

        out = [CField("alpha", "double", float(g.alpha)), CField("beta", "double", float(g.beta))]
        out += [CField(k, "array", tuple(vector(k, getattr(g, k), n).tolist()))
                for k in ("alpha1", "alpha2", "k", "xi", "lambda0", "lambda1", "lambda2")]
        out.append(CField("epsilon", "double", float(g.epsilon)))
        return out
    kp, kd = g.per_joint(n)
    return [CField("Kp", "array", tuple(kp.tolist())), CField("Kd", "array", tuple(kd.tolist()))]


def option_fields(controller) -> list[CField]:
    """The members of the controller's C options struct, in struct order."""
    name = _name_of(controller)
    out = [CField(k, "enum", getattr(controller, k)) for k in _C_OPTION_FIELDS[name]]
    if name == "ftnsm":
        out.append(CField("h0", "array", tuple(float(v) for v in controller.h0)))
    out += [CField(k, "enum", getattr(controller, k)) for k in _C_OPTION_FIELDS_AFTER_H0.get(name, ())]
    return out


def enum_constant(option: str, value: str) -> str:
    """C name of an option value: ``enum_constant('uv', 'corless') == 'FT_UV_CORLESS'``."""
    return f"FT_{option.upper()}_{value.upper()}"


def _c_double(v: float) -> str:
    v = float(v)
    if math.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    if not math.isfinite(v):
        raise ValueError(f"cannot write the non-finite value {v!r} into the C header")
    return repr(v)  # the shortest decimal that reads back to the same double


def _c_value(f: CField) -> str:
    if f.kind == "double":
        return _c_double(f.value)
    if f.kind == "int":
        return str(int(f.value))
    if f.kind == "array":
        return "{" + ", ".join(_c_double(v) for v in f.value) + "}"
    return enum_constant(f.name, f.value)


def render_header(controller, *, period: float = EXPORT_PERIOD, torque_limit=None, anti_windup="none",
                  source: str = "") -> str:
    """Text of ``ft_export.h``: the controller's gains, options and loop
    settings as const initialisers (positional, in struct order, each member
    named in a comment, valid C99 and C++), and ``ft_export_*`` aliases of its
    types and functions (used by example.c and ft_bench.c)."""
    name = _name_of(controller)
    from ._validate import choice, finite_float, vector

    period = finite_float("period", period, positive=True)
    anti_windup = choice("anti_windup", anti_windup, _ANTI_WINDUP)
    if torque_limit is None:
        lim = (math.inf,) * N_DOF
    else:
        lim = tuple(vector("torque_limit", torque_limit, N_DOF, allow_inf=True).tolist())
        if not all(v > 0 for v in lim):
            raise ValueError(f"torque_limit must be > 0 for every joint, got {list(lim)}")

    def block(ctype, var, fields):
        # positional (members in struct order) so that C++ before C++20 accepts it too
        body = ",\n".join(f"    /* .{f.name} = */ {_c_value(f)}" for f in fields)
        return f"static const {ctype} {var} = {{\n{body}\n}};\n"

    opts = ", ".join(f"{k}={v!r}" for k, v in controller.option_values().items())
    lines = [
        "/* Generated by `fixedtime export-c`: the gains and options of one controller as",
        " * const initialisers for the fixedtime C library (ft.h).",
        f" * controller: {name}",
        f" * options: {opts}",
    ]
    if source:
        lines.append(f" * gains from: {source}")
    lines += [
        " * The loop settings (ft_export_loop) are the example's: edit them for your loop. */",
        "#ifndef FIXEDTIME_FT_EXPORT_H",
        "#define FIXEDTIME_FT_EXPORT_H",
        "",
        "#include <math.h>",
        "",
        "#ifndef FT_NDOF",
        f"#define FT_NDOF {N_DOF}",
        "#endif",
        '#include "ft.h"',
        f"#if FT_NDOF != {N_DOF}",
        f'#error "these gains are for {N_DOF} joints: build with FT_NDOF = {N_DOF}"',
        "#endif",
        "",
        f'#define FT_EXPORT_CONTROLLER "{name}"',
        "",
        block(f"ft_{name}_gains", "ft_export_gains", gain_fields(controller)),
        block(f"ft_{name}_options", "ft_export_options", option_fields(controller)),
        block("ft_loop", "ft_export_loop", [CField("period", "double", float(period)),
                                            CField("torque_limit", "array", lim),
                                            CField("anti_windup", "enum", anti_windup)]),
        f"typedef ft_{name}_state ft_export_state;",
        f"#define ft_export_init ft_{name}_init",
        f"#define ft_export_step ft_{name}_step",
        "",
        "#endif /* FIXEDTIME_FT_EXPORT_H */",
        "",
    ]
    return "\n".join(lines)


def parse_header(text: str) -> dict:
    """{struct variable: {member: value}} of the initialisers in an exported
    header (numbers as float/int, arrays as tuples, enums as their C names)."""
    out = {}
    for var, body in re.findall(r"static const \w+ (\w+) = \{\n(.*?)\n\};", text, flags=re.S):
        members = {}
        for m, v in re.findall(r"^\s*/\* \.(\w+) = \*/ (\{[^}]*\}|[^,\n]+),?$", body, flags=re.M):
            members[m] = _parse_c_value(v.strip())
        out[var] = members
    return out


def _parse_c_value(v: str):
    if v.startswith("{"):
        return tuple(_parse_c_value(x.strip()) for x in v[1:-1].split(","))
    if v in ("HUGE_VAL", "-HUGE_VAL"):
        return math.inf if v[0] != "-" else -math.inf
    if re.fullmatch(r"-?\d+", v):
        return int(v)
    try:
        return float(v)
    except ValueError:
        return v


# ---- the export ---------------------------------------------------------------------------

def export_c(controller, out, *, torque_limit=None, anti_windup: str = "none", source: str = "") -> list[Path]:
    """Write the C library, ``ft_export.h`` for ``controller`` (a 2-joint
    fixedtime controller), the Makefile, CMakeLists.txt, the example and the
    timing loop into the folder ``out`` (created if needed). ``torque_limit``
    (per joint, None: none) and ``anti_windup`` ('none' | 'freeze') go into
    ``ft_export_loop``. Returns the paths written. ``make`` in ``out`` then
    builds ``./example``."""
    _name_of(controller)
    header = render_header(controller, torque_limit=torque_limit, anti_windup=anti_windup, source=source)
    out = check_output(out, kind="dir", flag="out")
    written = []
    with staged_folder(out) as stage:  # all or nothing: every file is ready before one lands in out
        for fname in SHIPPED_FILES:
            write_text(stage / fname, (C_DIR / fname).read_text())
            written.append(out / fname)
        write_text(stage / "ft_export.h", header)
        written.append(out / "ft_export.h")
    return written


# ---- compiling --------------------------------------------------------------------------

def find_compiler() -> str:
    """The C compiler: $CC, else cc, gcc or clang on PATH."""
    cc = os.environ.get("CC")
    if cc:
        return cc
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    raise FileNotFoundError("no C compiler found: install cc/gcc/clang or set CC")


def compile_c(sources, output, *, flags=BUILD_FLAGS, extra=(), cwd=None, cc=None):
    """Compile ``sources`` into ``output`` (libraries: pass '-shared' in extra);
    raises RuntimeError with the compiler's messages on failure."""
    for name, v in (("flags", flags), ("extra", extra)):
        if not isinstance(v, (list, tuple)) or not all(isinstance(f, str) for f in v):
            raise TypeError(f"{name} must be a sequence of compiler flags (strings), e.g. ('-O2',), got {v!r}")
    cmd = [cc or find_compiler(), *flags, *extra, "-o", str(output), *map(str, sources), "-lm"]
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"C compilation failed ({' '.join(cmd)}):\n{r.stdout}{r.stderr}")
    return r


# ---- ctypes binding ------------------------------------------------------------------------

_D = ctypes.c_double
_DN = _D * N_DOF


class _Input(ctypes.Structure):
    _fields_ = [("q", _DN), ("dq", _DN), ("q_d", _DN), ("dq_d", _DN), ("ddq_d", _DN),
                ("M0", _DN * N_DOF), ("C0dq", _DN), ("G0", _DN)]


class _Loop(ctypes.Structure):
    _fields_ = [("period", _D), ("torque_limit", _DN), ("anti_windup", ctypes.c_int)]


class _Output(ctypes.Structure):
    _fields_ = [("tau", _DN), ("command", _DN), ("sigma_norm", _D), ("saturated", ctypes.c_int)]


class _TwoLinkParams(ctypes.Structure):
    _fields_ = [(k, _D) for k in ("m1", "m2", "l1", "l2", "J1", "J2", "g")]


def _struct_type(name, fields):
    ct = {"double": _D, "int": ctypes.c_int, "enum": ctypes.c_int}
    return type(name, (ctypes.Structure,),
                {"_fields_": [(f.name, _DN if f.kind == "array" else ct[f.kind]) for f in fields]})


_STATE_FIELDS = {
    "ftnsm": [("h", _D * 2), ("ticks", ctypes.c_ulong), ("j1", _DN), ("j2", _DN), ("jkey_Delta", _DN),
              ("jkey_r", _D), ("jkey_code", ctypes.c_int)],
    "anftsmc": [("b0_hat", _DN), ("b1_hat", _DN), ("b2_hat", _DN), ("ticks", ctypes.c_ulong)],
    "ctc": [("ticks", ctypes.c_ulong)],
}


class CLibrary:
    """The C library compiled as a shared object in ``build_dir`` (a fresh
    temporary folder by default) and loaded with ctypes."""

    def __init__(self, build_dir=None, cc=None):
        build_dir = Path(build_dir or tempfile.mkdtemp(prefix="fixedtime-c-"))
        build_dir.mkdir(parents=True, exist_ok=True)
        self.path = build_dir / "libfixedtime_c.so"
        compile_c([C_DIR / s for s in LIBRARY_SOURCES], self.path,
                  extra=("-shared", "-fPIC", f"-I{C_DIR}"), cc=cc)
        self.lib = ctypes.CDLL(str(self.path))
        for name in _C_NAMES:
            fn = getattr(self.lib, f"ft_{name}_step")
            fn.restype = ctypes.c_int
            getattr(self.lib, f"ft_{name}_init").restype = None
        self.lib.ft_twolink_input.restype = None

    def controller(self, controller, *, period=EXPORT_PERIOD, torque_limit=None, anti_windup="none"):
        return CController(self, controller, period=period, torque_limit=torque_limit, anti_windup=anti_windup)


class CController:
    """One C controller behind a ctypes call, mirroring
    :class:`fixedtime.RealTimeController`: ``step(q, dq, ref)`` returns the
    applied torque and advances the state. The nominal model M0, C0 dq, G0
    comes from the C two-link model with the controller's model parameters."""

    def __init__(self, lib: CLibrary, controller, *, period=EXPORT_PERIOD, torque_limit=None,
                 anti_windup="none"):
        name = _name_of(controller)
        from .plants import TwoLinkArm

        if not isinstance(controller.model, TwoLinkArm):
            raise TypeError("CController needs a controller whose nominal model is a TwoLinkArm")
        self.name = name
        self._lib = lib
        gf, of = gain_fields(controller), option_fields(controller)
        self.gains = _struct_type(f"ft_{name}_gains", gf)(*[self._cval(f) for f in gf])
        self.options = _struct_type(f"ft_{name}_options", of)(*[self._cval(f) for f in of])
        lim = [math.inf] * N_DOF if torque_limit is None else [float(v) for v in torque_limit]
        self.loop = _Loop(float(period), _DN(*lim), _ANTI_WINDUP.index(anti_windup))
        self.state = type(f"ft_{name}_state", (ctypes.Structure,), {"_fields_": _STATE_FIELDS[name]})()
        p = controller.model.params
        self.model = _TwoLinkParams(p.m1, p.m2, p.l1, p.l2, p.J1, p.J2, p.g)
        self.input = _Input()
        self.output = _Output()
        self._step = getattr(lib.lib, f"ft_{name}_step")
        self._init = getattr(lib.lib, f"ft_{name}_init")
        self.reset()

    @staticmethod
    def _cval(f: CField):
        if f.kind == "array":
            return _DN(*f.value) if len(f.value) == N_DOF else (_D * len(f.value))(*f.value)
        if f.kind == "enum":
            return _option_code(f.name, f.value)
        return f.value

    def reset(self):
        self._init(ctypes.byref(self.state), ctypes.byref(self.options))

    def state_vector(self) -> np.ndarray:
        """The adaptive state in the Python layout (h1, h2) / (b0_hat, b1_hat, b2_hat) / ()."""
        if self.name == "ftnsm":
            return np.array(self.state.h[:])
        if self.name == "anftsmc":
            return np.concatenate([self.state.b0_hat[:], self.state.b1_hat[:], self.state.b2_hat[:]])
        return np.zeros(0)

    def step(self, q, dq, ref):
        """Applied torque for the measurement (q, dq) and reference (q_d, dq_d,
        ddq_d); raises FloatingPointError (state unchanged) on a non-finite result
        and ValueError (state unchanged) when the C step refuses the options."""
        inp = self.input
        qd, dqd, ddqd = ref
        for i in range(N_DOF):
            inp.q[i] = q[i]
            inp.dq[i] = dq[i]
            inp.q_d[i] = qd[i]
            inp.dq_d[i] = dqd[i]
            inp.ddq_d[i] = ddqd[i]
        self._lib.lib.ft_twolink_input(ctypes.byref(self.model), ctypes.byref(inp))
        code = self._step(ctypes.byref(self.gains), ctypes.byref(self.options), ctypes.byref(self.loop),
                          ctypes.byref(inp), ctypes.byref(self.state), ctypes.byref(self.output))
        if code == C_BAD_OPTION:
            raise ValueError(f"the C step returned {code} (FT_BAD_OPTION): it refuses these options")
        if code != 0:
            raise FloatingPointError(f"the C step returned {code} (non-finite torque or state derivative)")
        return np.array(self.output.tau[:])


def _option_code(option, value):
    for cls in _C_NAMES.values():
        if option in cls.OPTIONS:
            return list(cls.OPTIONS[option]).index(value)
    if option == "anti_windup":
        return _ANTI_WINDUP.index(value)
    raise KeyError(option)


# ---- timing -----------------------------------------------------------------------------------

def bench_c(controller=None, *, reps: int = 301, cc=None, flags=("-std=c99", "-O2", "-ffp-contract=off")) -> dict:
    """Time the exported step of ``controller`` (default: the paper's FTNSM)
    with the C timing loop ``ft_bench.c``: ``reps`` passes over 2000 prepared
    ticks, timed in chunks of 100 ticks. Returns the median, minimum and 90th
    percentile of the time per step [ns] over the chunks, with the compiler and
    flags. The step alone is timed, not the model or any Python."""
    if controller is None:
        controller = AdaptiveFTNSM()
    if isinstance(reps, bool) or not isinstance(reps, int) or not 1 <= reps <= 2001:
        raise ValueError(f"reps must be an integer in 1..2001, got {reps!r}")
    cc = cc or find_compiler()
    with tempfile.TemporaryDirectory(prefix="fixedtime-c-bench-") as d:
        export_c(controller, d)
        exe = Path(d) / "bench"
        compile_c(["ft_bench.c", *LIBRARY_SOURCES], exe, flags=flags, cwd=d, cc=cc)
        r = subprocess.run([str(exe), str(reps)], capture_output=True, text=True, check=True)
    vals = dict(re.findall(r"^(\w+)_wall_ns_per_step ([0-9.]+)$", r.stdout, flags=re.M))
    if set(vals) != {"median", "min", "p90"}:
        raise RuntimeError(f"unexpected output of the C timing loop:\n{r.stdout}{r.stderr}")
    return {"controller": controller.name, "median_ns": float(vals["median"]), "min_ns": float(vals["min"]),
            "p90_ns": float(vals["p90"]), "ticks": 2000, "chunk": 100, "passes": reps, "compiler": cc,
            "flags": " ".join(flags)}


def bench_c_step(controller=None, *, reps: int = 301, cc=None, flags=("-std=c99", "-O2", "-ffp-contract=off")):
    """Median wall time of one C step [ns] for ``controller`` (default: the
    paper's FTNSM), measured by the C timing loop (see :func:`bench_c`)."""
    return bench_c(controller, reps=reps, cc=cc, flags=flags)["median_ns"]
