"""The claim rules of the reproduce study on small synthetic inputs: each rule on both
sides of its threshold and inside the borderline band; the chattering rule also on a
synthetic switching law and on short closed-loop runs."""

import math

import numpy as np
import pytest

from fixedtime import metrics as M
import importlib

C = importlib.import_module("fixedtime.studies.reproduce.claims")  # the module (the package exports a function `claims`)


# ---- the margin mechanism --------------------------------------------------------------
def test_margin_is_relative_distance_and_marks_the_band():
    m = C.margin("x", 1.523, 1.5)
    assert m["margin"] == pytest.approx(0.023 / 1.5) and m["borderline"]
    assert not C.margin("x", 1.2, 1.5)["borderline"] and C.margin("x", 1.2, 1.5)["margin"] == pytest.approx(-0.2)
    assert not C.margin("x", 1.7, 1.5)["borderline"]
    assert C.margin("x", 1.36, 1.5)["borderline"] and not C.margin("x", 1.34, 1.5)["borderline"]
    # a spread across the threshold is borderline even with the median far from it
    assert C.margin("x", 2.0, 1.1, spread=(1.0, 2.5))["borderline"]
    assert not C.margin("x", 2.0, 1.1, spread=(1.5, 2.5))["borderline"]
    assert math.isinf(C.margin("x", math.inf, 1.5)["margin"]) and not C.margin("x", math.inf, 1.5)["borderline"]
    assert C.margin("x", float("nan"), 1.5)["borderline"]
    with pytest.raises(ValueError, match="threshold"):
        C.margin("x", 1.0, 0.0)


def test_decide_and_margin_text():
    mg = [C.margin("a", 1.0, 2.0), C.margin("b", 1.05, 1.0)]
    assert C.decide("holds", mg) == ("borderline", "holds")
    assert C.decide("fails", mg[:1]) == ("fails", "fails")
    txt = C.margin_text(mg)
    assert "a 1 vs 2 (-50.0 %)" in txt and "b 1.05 vs 1 (+5.0 %, BORDERLINE)" in txt


# ---- synthetic data dicts ---------------------------------------------------------------
def _run(rms=(1.0, 1.0), conv=(1.0, 1.0)):
    return {"metrics": {"rms_error": list(rms), "convergence_time": {"0.01": list(conv), "0.1": list(conv)},
                        "status": "ok", "t_stop": 30.0}}


def _data(**runs):
    base = {k: _run() for k in ("ctc", "anftsmc", "ftnsm", "ftnsm_case1", "ftnsm_case2", "ftnsm_case3",
                                "ftnsm_printed", "ftnsm_printed_case2", "ftnsm_printed_case3", "anftsmc_printed")}
    base.update(runs)
    return {"runs": base, "window": [5.0, 30.0], "t_final": 30.0, "cutoff": 20.0}


def _verdict(k, data, rd="default"):
    row = next(c for c in C.claims_for(data, (k,)) if c["id"] == k)
    return row[rd]["verdict"], row[rd]


@pytest.mark.parametrize("times, verdict", [
    ((1.0, 1.1, 1.2), "holds"),          # ratio 1.2, slowest 1.2 s: both clear
    ((1.0, 1.4, 1.523), "borderline"),   # the printed reading's 1.523 against 1.5
    ((1.0, 1.2, 1.45), "borderline"),    # just below 1.5, inside the band
    ((1.0, 1.5, 2.0), "partly"),         # clearly not similar, all within 2.3 s
    ((1.0, 1.2, 2.2), "borderline"),     # 2.2 s is within 10 % of 2.3 s
    ((2.8, 3.0, 3.1), "partly"),         # similar (1.107), not within 2.3 s (3.1 s: +35 %)
    ((3.0, 3.3, math.inf), "fails"),     # never settles
])
def test_claim3_similar_convergence(times, verdict):
    data = _data(**{f"ftnsm_case{k + 1}": _run(conv=(0.5, t)) for k, t in enumerate(times)})
    v, row = _verdict(3, data)
    assert v == verdict, row["measured"]
    if v == "borderline":
        assert "BORDERLINE" in row["measured"] and row["rule_verdict"] in ("holds", "partly", "fails")


@pytest.mark.parametrize("f, a, c, verdict", [
    (0.5, 1.0, 2.0, "holds"), (2.0, 1.0, 0.5, "fails"), (0.5, 1.0, 0.5, "partly"),
    (0.95, 1.0, 2.0, "borderline"), (1.05, 1.0, 2.0, "borderline")])
def test_claim1_tracking_order(f, a, c, verdict):
    data = _data(ftnsm=_run(rms=(f, f)), anftsmc=_run(rms=(a, a)), ctc=_run(rms=(c, c)))
    assert _verdict(1, data)[0] == verdict


def _bounds(ts=7.0, ta=11.0, tb=13.0, worst=3.9, T=(17.7, 50.5), settle=1.0):
    rows = []
    for surf, t in (("ftnsm", worst), ("huang_jia", worst + 2), ("ni", worst + 1)):
        rows.append({"surface": surf, "direction": [1.0, 1.0], "start": 1.0, "z0_norm": 1.4, "time": t,
                     "within": t <= ts if surf == "ftnsm" else True})
    est = {"T_min": T[0], "T_max": T[1], "rows": [{"l": 0.6}, {"l": 1000.0}], "l_for_paper_T": 1.01}
    return {"theorem1": {"overall": ts}, "remark2": {"T_a": ta, "T_b_derived": tb, "T_b_printed": tb},
            "theorem1_check": rows, "theorem1_check_norm": "2", "settling_estimate": est}


@pytest.mark.parametrize("ts, ta, tb, verdict", [
    (7.0, 11.0, 13.0, "holds"), (7.0, 11.0, 7.02, "borderline"), (7.0, 11.0, 6.0, "partly"),
    (7.0, 6.0, 6.0, "fails"), (7.0, 6.6, 5.0, "borderline")])
def test_claim5_remark2(ts, ta, tb, verdict):
    data = _data()
    data["bounds"] = _bounds(ts, ta, tb)
    assert _verdict(5, data)[0] == verdict


@pytest.mark.parametrize("worst, T, settle, verdict", [
    (3.9, (17.7, 50.5), 1.0, "partly"),     # the reconstruction leaves T open
    (3.9, (20.0, 21.5), 1.0, "holds"),      # pinned within 10 % ...
    (3.9, (19.0, 21.0), 1.0, "borderline"),  # ... but 19 s is 9.5 % off: within 10 % of the 10 % limit
    (9.0, (20.0, 21.5), 1.0, "fails"),      # reduced dynamics slower than (15)
    (6.8, (20.0, 21.5), 1.0, "borderline"),  # 6.8 s against 7 s
    (3.9, (20.0, 21.5), 25.0, "partly")])   # a case settles after 21 s
def test_claim4_bound_and_reconstruction(worst, T, settle, verdict):
    data = _data(**{f"ftnsm_case{k}": _run(conv=(settle, settle)) for k in (1, 2, 3)})
    data["bounds"] = _bounds(worst=worst, T=T)
    v, row = _verdict(4, data)
    assert v == verdict, row["measured"]
    assert "2-norm" in row["measured"]


def _walls(ctc, anf, ftn, n=9, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    j = lambda x: (x * (1 + jitter * rng.uniform(-1, 1, n))).tolist()  # noqa: E731
    return {"timing": {"walls": {"ctc": j(ctc), "anftsmc": j(anf), "ftnsm": j(ftn), "ftnsm_printed": j(ftn)},
                       "matlab": {"ctc": 1.5, "anftsmc": 2.8, "ftnsm": 3.51}, "repeats": n}}


@pytest.mark.parametrize("walls, verdict", [
    (_walls(1.0, 2.0, 4.0), "holds"),
    (_walls(1.0, 2.0, 1.5), "partly"),               # FTNSM faster than ANFTSMC, still slower than CTC
    (_walls(1.0, 0.5, 0.6), "fails"),
    (_walls(1.0, 0.5, 1.05), "borderline"),          # fails, but FTNSM/CTC = 1.05 is near 1.1
    (_walls(1.0, 1.5, 1.6), "borderline"),           # partly, FTNSM/ANFTSMC = 1.067 is near 1.1
    (_walls(1.0, 2.0, 2.1), "borderline"),           # FTNSM/ANFTSMC = 1.05 is within 10 % of 1.1
    (_walls(1.0, 1.6, 2.6, jitter=0.3), "borderline"),  # medians clear, spread crosses 1.1
])
def test_claim6_timing(walls, verdict):
    data = _data()
    data.update(walls)
    v, row = _verdict(6, data)
    assert v == verdict, row["measured"]
    assert "min-max" in row["measured"] and "vs 3.51/1.5" not in row["measured"]


def test_timing_ratios_are_per_repeat():
    w = {"ctc": [1.0, 2.0, 4.0], "anftsmc": [2.0, 2.0, 2.0], "ftnsm": [3.0, 3.0, 3.0]}
    r = C.timing_ratios(w, "ftnsm")
    assert r["FTNSM/CTC"]["values"] == [3.0, 1.5, 0.75] and r["FTNSM/CTC"]["median"] == 1.5
    assert r["FTNSM/ANFTSMC"]["min"] == r["FTNSM/ANFTSMC"]["max"] == 1.5


# ---- claim 2: the chattering rule ------------------------------------------------------
@pytest.mark.parametrize("step, hf, verdict", [
    ((0.5, 0.5), (0.4, 0.6), "holds"), ((1.0, 0.98), (9.0, 19.0), "fails"), ((0.5, 1.0), (0.5, 0.5), "partly"),
    ((0.5, 0.5), (0.5, 5.9), "partly"), ((0.72, 0.5), (0.5, 0.5), "borderline"),
    ((0.5, 0.5), (1.9, 0.5), "borderline")])
def test_chatter_verdict(step, hf, verdict):
    ch = {"step_ratio": list(step), "hf_ratio": list(hf)}
    assert C.decide(*C.chatter_verdict(ch))[0] == verdict


def _one_dof(law, dt, t_final=4.0):
    """x'' = u + d(t) by classic RK4, the law evaluated at every stage; u recorded at t_k."""
    n = int(round(t_final / dt))
    t = np.arange(n + 1) * dt
    d = lambda s: 2.0 * np.sin(2 * np.pi * 0.5 * s) + 0.3 * np.sin(2 * np.pi * 100 * s)  # noqa: E731
    f = lambda s, y: np.array([y[1], law(y) + d(s)])  # noqa: E731
    y = np.array([1.0, 0.0])
    u = np.empty(n + 1)
    for k in range(n + 1):
        u[k] = law(y)
        if k == n:
            break
        s = t[k]
        k1 = f(s, y)
        k2 = f(s + dt / 2, y + dt / 2 * k1)
        k3 = f(s + dt / 2, y + dt / 2 * k2)
        k4 = f(s + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return M.trace(t, u[:, None])


def pd(y):
    return -100.0 * y[0] - 20.0 * y[1]


def sign_law(y):
    return pd(y) - 5.0 * np.sign(y[1] + 10.0 * y[0])


@pytest.mark.parametrize("law, verdict", [(sign_law, "fails"), (pd, "holds")])
def test_chatter_numbers_on_a_synthetic_switching_law(law, verdict):
    base = _one_dof(pd, 1e-3)
    ch = C.chatter_numbers(_one_dof(law, 1e-3), _one_dof(law, 5e-4), base, 1.0, (1.0, 4.0))
    v, _ = C.chatter_verdict(ch)
    assert v == verdict, ch
    if law is sign_law:
        assert ch["step_ratio"][0] > 0.9 and ch["step"][0] >= 9.0     # the jump of 2 x 5 N m stays
    else:
        assert ch["step_ratio"][0] == pytest.approx(0.5, abs=0.02) and ch["hf_ratio"][0] == pytest.approx(1.0)


# short closed-loop runs (4 s): the rule tells the laws apart
T_SHORT = 4.0


@pytest.fixture(scope="module")
def ctc_base():
    from fixedtime.scenarios import load_scenario
    return load_scenario("section_4_1").run("ctc").run(T_SHORT)


def _closed_loop(controller, settings):
    from dataclasses import replace

    from fixedtime.scenarios import load_scenario
    spec = replace(load_scenario("section_4_1").run("ftnsm" if controller == "ftnsm" else "anftsmc"),
                   settings=settings)
    half = replace(spec, sim={**spec.sim, "dt": spec.options.dt / 2})
    return spec.run(T_SHORT), half.run(T_SHORT)


@pytest.mark.parametrize("controller, settings, ok", [
    ("ftnsm", {}, True),
    ("anftsmc", {"epsilon": 0.001}, False),
    ("ftnsm", {"uv": "printed"}, False),
    ("ftnsm", {"uv": "printed", "j_coeff": "printed"}, False),
])
def test_chattering_rule_on_closed_loop_runs(ctc_base, controller, settings, ok):
    res, half = _closed_loop(controller, settings)
    ch = C.chatter_numbers(res, half, ctc_base, 2.0, (2.0, T_SHORT))
    v, mg = C.decide(*C.chatter_verdict(ch))
    if ok:
        assert v == "holds", mg
    else:
        assert v != "holds", mg
