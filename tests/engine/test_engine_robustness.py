"""No input, however wrong, crashes or aborts the process.

Every call that could reach the C engine with bad data runs in a child interpreter
(``sys.executable -c``): the test asserts the child exits cleanly (return code 0, no
signal) and that each bad input met either a clear error (TypeError / ValueError
naming the argument) or a run that ended with a status ("non-finite" / "diverged")
and kept what it computed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from fixedtime import AdaptiveFTNSM, PaperReference, TwoLinkArm, simulate, simulate_batch
from fixedtime.controllers.anftsmc import ANFTSMC

TRUE = TwoLinkArm.paper_true()
NOMINAL = TwoLinkArm.paper_nominal()
REF = PaperReference()


def run_child(code, timeout=240):
    """Run ``code`` in a fresh interpreter; it prints one JSON line last. Returns it."""
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, (f"child ended with return code {proc.returncode} "
                                  f"({'signal ' + str(-proc.returncode) if proc.returncode < 0 else 'error'})\n"
                                  f"stdout: {proc.stdout[-3000:]}\nstderr: {proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------
# the raw fixedtime._engine functions: every argument replaced by wrong values
# ---------------------------------------------------------------------------------------
FUZZ_CHILD = r'''
import json, re
import numpy as np
import fixedtime._engine as e
from fixedtime import AdaptiveFTNSM, TwoLinkArm
from fixedtime.controllers.anftsmc import ANFTSMC
from fixedtime.controllers.ctc import ComputedTorque

z = lambda *s: np.zeros(s)
nom = TwoLinkArm.paper_nominal()
calls = {}
for ctrl in (AdaptiveFTNSM(model=nom), ANFTSMC(model=nom), ComputedTorque(model=nom)):
    code, g, o = ctrl.kernel_spec()
    nx = max(ctrl.n_state, 1)
    wsize = max(e.law_info(code, 2)[5], 1)  # the law's own scratch: G0 and C0 are None (it reads neither)
    calls["law_eval/" + ctrl.name] = ("law_eval", [code, g, o, 0.0, 0.5, z(2) + 0.1, z(2), z(2), z(2), z(2), z(nx),
                                                   np.eye(2), z(2), None, None, z(2), z(nx), z(wsize)])
code, g, o = AdaptiveFTNSM(model=nom).kernel_spec()
calls["ftnsm_surface"] = ("ftnsm_surface", [g, o, z(7, 2)])
calls["ftnsm_implicit_update"] = ("ftnsm_implicit_update", [g, o, 1e-3, 0.1, 1.0, 0.5, z(7, 2)])
pc, p = TwoLinkArm.paper_true().kernel_spec()
calls["mcg"] = ("mcg", [pc, p, z(2), z(2), z(2, 2), z(2, 2), z(2)])
calls["gaussian"] = ("gaussian", [1, 2, 3, 4])
if hasattr(e, "plant_accel"):
    ws = z(max(int(e.plant_work_size(pc, 2)), 1))
    calls["plant_accel"] = ("plant_accel", [pc, p, z(2), z(2), z(2), z(2), z(2), ws])
    calls["model_bias"] = ("model_bias", [pc, p, z(2), z(2), z(2, 2), z(2), ws])
# a small tree: the paper's arm as a URDF-free tree row is not public, so take a robot if
# Pinocchio is there, else skip the tree functions
try:
    from fixedtime.plants.tree import tree_params
    import pinocchio as pin
    model = pin.buildSampleModelManipulator()
    tp = tree_params(model)
    n = int(tp[0])
    tw = z(e.tree_work_size(n))
    calls["tree_mass"] = ("tree_mass", [tp, z(n), z(n, n), tw])
    calls["tree_bias"] = ("tree_bias", [tp, z(n), z(n), z(n), tw])
    calls["tree_coriolis"] = ("tree_coriolis", [tp, z(n), z(n), z(n, n), z(e.tree_coriolis_work_size(n))])
    calls["tree_forward"] = ("tree_forward", [tp, z(n), z(n), z(n), z(n), z(n, n), z(n), z(n, n), tw])
except Exception as exc:
    calls_note = repr(exc)

def names_of(fname):
    m = re.match(r"\s*\w+\((.*?)\)", getattr(e, fname).__doc__ or "")
    return [a.strip() for a in m.group(1).split(",")] if m else []

def bad_values(v):
    """Wrong things in place of a valid argument v (None is no substitute where None is valid)."""
    out = ([] if v is None else [("None", None)]) + [("str", "x"), ("object", object())]
    if isinstance(v, np.ndarray):
        out += [("float32", v.astype(np.float32)), ("int32", v.astype(np.int32)),
                ("short", np.zeros(max(v.size - 1, 0), v.dtype)), ("long", np.zeros(v.size + 3, v.dtype)),
                ("empty", np.zeros(0, v.dtype)), ("list", v.tolist()),
                ("readonly", np.frombuffer(v.tobytes(), dtype=v.dtype).reshape(v.shape))]
        if v.size >= 2:
            out.append(("strided", np.repeat(v.ravel(), 2)[::2].reshape(v.shape) if v.ndim == 1 else v.T.copy().T[..., :]))
            out.append(("noncontig", np.zeros(2 * v.size, v.dtype)[::2]))
        if v.dtype.kind == "f":
            out += [("nan", np.full_like(v, np.nan)), ("inf", np.full_like(v, np.inf)),
                    ("huge", np.full_like(v, 1e300))]
        if v.dtype.kind == "i":
            out += [("codes99", np.full_like(v, 99)), ("codes-1", np.full_like(v, -1)),
                    ("codesbig", np.full_like(v, 2**62))]
    elif isinstance(v, float):
        out += [("nan", float("nan")), ("inf", float("inf")), ("-1", -1.0), ("huge", 1e300), ("array", np.zeros(2))]
    elif isinstance(v, (int, np.integer)):
        out += [("-1", -1), ("99", 99), ("2**40", 2**40), ("2**70", 2**70), ("float", 0.5)]
    return out

report = {"calls": sorted(calls), "unnamed": [], "other": [], "accepted": [], "raised": 0}
for key, (fname, args) in calls.items():
    f = getattr(e, fname)
    f(*[a.copy() if isinstance(a, np.ndarray) else a for a in args])  # the valid call works
    names = names_of(fname)
    for i, v in enumerate(args):
        for label, bad in bad_values(v):
            a = [x.copy() if isinstance(x, np.ndarray) else x for x in args]
            a[i] = bad
            try:
                f(*a)
                report["accepted"].append(f"{key} arg {i} {label}")
            except (TypeError, ValueError, OverflowError) as exc:
                report["raised"] += 1
                msg = str(exc)
                name = names[i] if i < len(names) else None
                # law_eval, plant_accel and model_bias read the joint count n from q: a q of
                # the wrong length is reported as the rows that do not fit n joints, or as n
                n_from_q = (fname in ("law_eval", "plant_accel", "model_bias") and name == "q"
                            and label in ("short", "long", "empty"))
                if n_from_q and ("joint" in msg or "n must be" in msg):
                    name = None
                if (isinstance(bad, np.ndarray) and label in ("float32", "int32", "short", "long", "empty")
                        and name and name not in msg):
                    report["unnamed"].append(f"{key} arg {i} ({name}) {label}: {msg}")
            except Exception as exc:  # anything but a clear error
                report["other"].append(f"{key} arg {i} {label}: {type(exc).__name__}: {exc}")
    # too few and too many arguments
    for a in (args[:-1], args + [0]):
        try:
            f(*a)
            report["accepted"].append(f"{key} with {len(a)} arguments")
        except TypeError:
            report["raised"] += 1
print(json.dumps(report))
'''


@pytest.fixture(scope="module")
def fuzz_report():
    return run_child(FUZZ_CHILD)


def test_raw_engine_functions_survive_every_wrong_argument(fuzz_report):
    r = fuzz_report
    assert {"law_eval/ftnsm", "law_eval/anftsmc", "law_eval/ctc", "mcg", "ftnsm_surface"} <= set(r["calls"])
    assert r["raised"] > 300
    assert r["other"] == [], r["other"]


def test_wrong_arrays_are_refused_naming_the_argument(fuzz_report):
    assert fuzz_report["unnamed"] == [], fuzz_report["unnamed"]


def test_what_the_raw_functions_accept(fuzz_report):
    """Accepted substitutions must be harmless values of the right kind only: NaN, inf
    and huge numbers in value arrays or scalars (the engine computes with them and
    reports non-finite results) and readonly/strided copies that are still valid. Never
    an option code outside its option's values (each law family lists them; the engine's
    bindings refuse the rest), a wrong dtype, a wrong length, None or a string."""
    allowed = ("nan", "inf", "huge", "-1", "99", "2**40", "list", "readonly", "strided", "float")
    bad = [a for a in fuzz_report["accepted"] if a.split()[-1] not in allowed]
    assert bad == [], bad


# ---------------------------------------------------------------------------------------
# the public API with wrong numbers: clear errors before the engine
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("dt, match", [(0.0, "dt must be > 0"), (-1e-3, "dt must be > 0"),
                                       (float("nan"), "dt must be finite"), (float("inf"), "dt")])
def test_bad_step_is_a_clear_error(dt, match):
    with pytest.raises(ValueError, match=match):
        simulate(TRUE, AdaptiveFTNSM(model=NOMINAL), REF, q0=[0.5, -0.4], t_final=1.0, dt=dt)
    with pytest.raises(ValueError, match=match):
        simulate_batch(TRUE, AdaptiveFTNSM(model=NOMINAL), REF, q0=[[0.5, -0.4]], t_final=1.0, dt=dt)


@pytest.mark.parametrize("q0", [[np.nan, 0.0], [0.0, np.inf]])
def test_nan_state_is_a_clear_error(q0):
    with pytest.raises(ValueError, match="q0 must be finite"):
        simulate(TRUE, AdaptiveFTNSM(model=NOMINAL), REF, q0=q0, t_final=1.0, dt=1e-3)
    c = AdaptiveFTNSM(model=NOMINAL)
    with pytest.raises(ValueError, match="q must be finite|q"):
        c.output(0.0, q0, [0.0, 0.0], ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]))


@pytest.mark.parametrize("val", [np.nan, np.inf])
def test_nonfinite_gain_rows_are_clear_errors(val):
    c = AdaptiveFTNSM(model=NOMINAL)
    g = c.gains_row().copy()
    g[-3] = val
    with pytest.raises(ValueError, match="gains must be finite"):
        simulate_batch(TRUE, c, REF, q0=[[0.5, -0.4]], gains=g[None], check_gains=False, t_final=0.1, dt=1e-3)


# ---------------------------------------------------------------------------------------
# the engine with numbers no loop can use: a status, never a crash
# ---------------------------------------------------------------------------------------
STATUS_CHILD = r'''
import json
import numpy as np
import fixedtime._engine as e
from fixedtime import AdaptiveFTNSM, PaperReference, TwoLinkArm, simulate, simulate_batch
from fixedtime.controllers.anftsmc import ANFTSMC

T, N, R = TwoLinkArm.paper_true(), TwoLinkArm.paper_nominal(), PaperReference()
out = {}

def summary(r):
    return {"status": str(r.status.value if hasattr(r.status, "value") else r.status), "t_stop": float(r.t_stop),
            "samples": int(r.q.shape[0]), "finite": bool(np.isfinite(r.q).all()),
            "t_last": float(r.t[-1]), "message": r.message}

# a huge gain (1e300): the torque overflows
c = AdaptiveFTNSM(model=N)
g = c.gains_row().copy()
g[-3] = 1e300
b = simulate_batch(T, c, R, q0=np.array([[0.5, -0.4], [0.4, -0.3]]), gains=np.stack([g, c.gains_row()]),
                   check_gains=False, t_final=0.2, dt=1e-3, save_every=1, window=None)
out["huge_gain"] = {"status": [str(s) for s in b.status], "t_stop": b.t_stop.tolist(),
                    "finite_q": bool(np.isfinite(b.q[0][: int(round(b.t_stop[0] / 1e-3)) + 1]).all())}

# a mass matrix that is not positive definite: the two-link row hacked through kernel_spec
class Hacked(TwoLinkArm):
    def kernel_spec(self):
        code, p = super().kernel_spec()
        p = p.copy()
        p[4] = -100.0  # J1 < 0: M11 < 0
        return code, p

out["non_pd_plant"] = summary(simulate(Hacked(T.params), AdaptiveFTNSM(model=N), R, q0=[0.5, -0.4],
                                       t_final=0.1, dt=1e-3))
out["non_pd_model"] = summary(simulate(T, AdaptiveFTNSM(model=Hacked(N.params)), R, q0=[0.5, -0.4],
                                       t_final=0.1, dt=1e-3))

# a diverging run (the printed ANFTSMC) ends with its status and keeps what it computed
out["diverging"] = summary(simulate(T, ANFTSMC(model=N, sign_convention="printed"), R, q0=[0.5, -0.4],
                                    t_final=2.0, dt=1e-3))

# the raw law with a NaN state and NaN / inf / huge gains returns, with NaN or inf in tau
z = lambda *s: np.zeros(s)
raw = {}
for name, ctrl in (("ftnsm", AdaptiveFTNSM(model=N)), ("ftnsm_implicit", AdaptiveFTNSM(model=N, discretization="implicit")),
                   ("anftsmc", ANFTSMC(model=N))):
    code, g, o = ctrl.kernel_spec()
    nx = ctrl.n_state
    h = 1e-3 if "implicit" in name else 0.0
    for label, mutate in (("nan_q", lambda a: a.__setitem__("q", np.array([np.nan, 0.1]))),
                          ("nan_gain", lambda a: a["g"].__setitem__(slice(None), np.nan)),
                          ("inf_gain", lambda a: a["g"].__setitem__(slice(None), np.inf)),
                          ("huge_gain", lambda a: a["g"].__setitem__(slice(None), 1e300)),
                          ("non_pd_M0", lambda a: a.__setitem__("M0", -np.eye(2)))):
        a = dict(g=g.copy(), q=np.array([0.3, 0.1]), M0=np.eye(2))
        mutate(a)
        tau = z(2)
        e.law_eval(code, a["g"], o, h, 0.0, a["q"], z(2) + 0.2, z(2), z(2), z(2), z(nx) + 0.1, a["M0"], z(2), None,
                   None, tau, z(nx), z(max(e.law_info(code, 2)[5], 1)))
        raw[f"{name}/{label}"] = bool(np.isfinite(tau).all())
out["raw_law"] = raw

# the raw plants: a not positive definite mass matrix is reported, a NaN state gives NaN
pc, p = T.kernel_spec()
acc = z(2)
if hasattr(e, "plant_accel"):
    ws = z(max(int(e.plant_work_size(pc, 2)), 1))
    bad = p.copy()
    bad[4] = -100.0
    out["plant_accel_non_pd"] = bool(e.plant_accel(pc, bad, z(2), z(2), z(2), z(2), acc, ws))
    # q2 enters M: a NaN there is refused; q1 enters only G: M stays positive definite
    # and the acceleration is NaN
    out["plant_accel_nan_q2"] = bool(e.plant_accel(pc, p, np.array([0.0, np.nan]), z(2), z(2), z(2), acc, ws))
    ok = e.plant_accel(pc, p, np.array([np.nan, 0.0]), z(2), z(2), z(2), acc, ws)
    out["plant_accel_nan_q1"] = [bool(ok), bool(np.isfinite(acc).all())]
try:
    import pinocchio as pin
    from fixedtime.plants.tree import tree_params
    tp = tree_params(pin.buildSampleModelManipulator())
    n = int(tp[0])
    tw = z(e.tree_work_size(n))
    ok = e.tree_forward(tp, z(n), z(n), z(n), z(n), z(n, n), z(n), z(n, n), tw)
    # every link's mass made negative (offsets: the row layout of ft_tree.c is not needed:
    # scale the whole inertial part by -1 through the public scaled robot is not available
    # for a sample model, so flip the row's mass entries found as the sample's masses)
    masses = [model_inertia.mass for model_inertia in pin.buildSampleModelManipulator().inertias[1:]]
    neg = tp.copy()
    for m in set(masses):
        if m > 0:
            neg[np.isclose(neg, m, rtol=0, atol=0)] = -m
    out["tree_forward_ok"] = bool(ok)
    out["tree_forward_negative_mass"] = bool(e.tree_forward(neg, z(n), z(n), z(n), z(n), z(n, n), z(n), z(n, n), tw))
    out["tree_forward_nan"] = bool(e.tree_forward(tp, z(n) + np.nan, z(n), z(n), z(n), z(n, n), z(n), z(n, n), tw))
except ImportError:
    pass
print(json.dumps(out))
'''


@pytest.fixture(scope="module")
def status_report():
    return run_child(STATUS_CHILD)


def test_huge_gain_ends_non_finite_and_keeps_the_other_row(status_report):
    r = status_report["huge_gain"]
    assert r["status"] == ["non-finite", "ok"]
    assert r["t_stop"][0] < 0.2 and r["t_stop"][1] == pytest.approx(0.2)
    assert r["finite_q"]


@pytest.mark.parametrize("which", ["non_pd_plant", "non_pd_model"])
def test_non_positive_definite_mass_ends_with_a_status(status_report, which):
    r = status_report[which]
    assert r["status"] in ("non-finite", "diverged"), r
    assert r["samples"] >= 1 and r["finite"]
    assert r["t_last"] == pytest.approx(r["t_stop"])


def test_diverging_run_keeps_what_it_computed(status_report):
    r = status_report["diverging"]
    assert r["status"] == "diverged"
    assert 0.0 < r["t_stop"] < 2.0
    assert r["samples"] == round(r["t_stop"] / 1e-3) + 1 and r["finite"]
    assert r["t_last"] == pytest.approx(r["t_stop"])
    assert "diverged" in r["message"]


def test_raw_law_with_nan_or_huge_numbers_returns(status_report):
    raw = status_report["raw_law"]
    assert len(raw) == 15
    # a NaN state or a NaN gain cannot give a finite torque
    for name in ("ftnsm", "ftnsm_implicit", "anftsmc"):
        assert raw[f"{name}/nan_q"] is False
        assert raw[f"{name}/nan_gain"] is False


def test_raw_plants_report_a_mass_matrix_they_cannot_solve(status_report):
    r = status_report
    if "plant_accel_non_pd" in r:
        assert r["plant_accel_non_pd"] is False
        assert r["plant_accel_nan_q2"] is False
        assert r["plant_accel_nan_q1"] == [True, False]
    if "tree_forward_ok" in r:
        assert r["tree_forward_ok"] is True
        assert r["tree_forward_negative_mass"] is False
        assert r["tree_forward_nan"] is False


@pytest.mark.parametrize("code", [99, -1, 2**40])
def test_option_codes_out_of_range_are_clear_errors(code):
    """The public batch checks every option code against its option's values (the raw
    law_eval does not: an unknown code reads as a neighbouring reading, see above)."""
    c = AdaptiveFTNSM(model=NOMINAL)
    o = np.full((1, 8), code, dtype=np.int64)
    with pytest.raises(ValueError, match=r"options\[0, 0\] \(j_coeff\) must be a code in 0..1"):
        simulate_batch(TRUE, c, REF, q0=[[0.5, -0.4]], options=o, t_final=0.1, dt=1e-3)
    o = np.zeros((1, 1), dtype=np.int64) + code
    with pytest.raises(ValueError, match="sign_convention"):
        simulate_batch(TRUE, ANFTSMC(model=NOMINAL), REF, q0=[[0.5, -0.4]], options=o, t_final=0.1, dt=1e-3)
