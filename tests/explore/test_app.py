"""The explorer's Bokeh document driven from Python (no browser): inputs, reruns, pin/compare."""

import importlib.util

import numpy as np
import pytest

pytest.importorskip("bokeh")

from bokeh.document import Document

from fixedtime import metrics, paper, robots
from fixedtime.bounds import theorem1_bound
from fixedtime.controllers.factory import make_controller
from fixedtime.explore.app import envelope_indices, make_document
from fixedtime.explore.config import ExploreConfig, RobotSpec
from fixedtime.simulate import simulate


def _doc(base=None):
    doc = Document()
    if base is None:
        make_document(doc)
    else:
        make_document(doc, base)
    return doc


def _flush(doc):
    """Run the rerun the page's server would run on its next tick."""
    for cb in list(doc.session_callbacks):
        doc.remove_next_tick_callback(cb)
        cb.callback()


def _set(doc, name, value):
    doc.get_model_by_name(name).value = value
    _flush(doc)


def _run(controller, settings):
    s = paper.paper_case(1)
    return simulate(s.plant, make_controller(controller, s.model, settings), s.reference, q0=s.q0,
                    t_final=paper.T_FINAL, dt=paper.DT, disturbance=s.disturbance)


def test_envelope_keeps_extremes_of_every_stretch():
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(size=30001))
    k = envelope_indices([y], buckets=600)
    assert k[0] == 0 and k[-1] == y.size - 1 and k.size < 2000
    b = -(-y.size // 600)
    for a in range(0, y.size, b):  # brute force over each stretch
        m = (k >= a) & (k < a + b)
        assert y[k[m]].max() == y[a:a + b].max() and y[k[m]].min() == y[a:a + b].min()


def test_pinned_configuration_is_overlaid_and_the_current_one_moves_on():
    doc = _doc()
    _set(doc, "gain_alpha3", 1.5)
    doc.get_model_by_name("pin")._trigger_event(_click_event(doc.get_model_by_name("pin")))
    _flush(doc)
    assert doc.get_model_by_name("compare").value == "pinned"
    _set(doc, "gain_alpha3", 0.5)
    main = doc.get_model_by_name("main_data").data
    cmp = doc.get_model_by_name("compare_data").data
    now = _run("ftnsm", {"alpha3": 0.5})
    pinned = _run("ftnsm", {"alpha3": 1.5})
    np.testing.assert_array_equal(main["e1"], now.error[main["k"], 0])
    np.testing.assert_array_equal(cmp["e1"], pinned.error[cmp["k"], 0])
    assert "--set alpha3=0.5" in doc.get_model_by_name("command").value


def test_switching_controllers_keeps_each_ones_inputs():
    doc = _doc()
    _set(doc, "gain_Gamma", 0.05)
    _set(doc, "controller", "ctc")
    assert doc.get_model_by_name("plot_adaptive").title.text.endswith("(ctc has none)")
    _set(doc, "gain_Kp", 100.0)
    assert "--set Kp=100.0" in doc.get_model_by_name("command").value
    _set(doc, "controller", "ftnsm")
    assert doc.get_model_by_name("gain_Gamma").value == 0.05
    assert "--set Gamma=0.05" in doc.get_model_by_name("command").value


def test_bad_input_clears_everything_and_says_why():
    doc = _doc()
    _set(doc, "gain_varphi", 1.5)
    err = doc.get_model_by_name("error").text
    assert "varphi must satisfy 0 &lt; varphi &lt; 1, got 1.5" in err
    assert doc.get_model_by_name("main_data").data["t"].size == 0
    assert doc.get_model_by_name("gains_toml").data["text"] == [""]
    _set(doc, "gain_varphi", 0.7)
    _set(doc, "torque_limit", -3.0)  # simulate's own check
    assert "torque_limit must be &gt; 0 for every joint" in doc.get_model_by_name("error").text


def test_log_scale_plot_draws_the_run_while_shown():
    """The log-scale plot is fed only while it is shown: then it draws |e| of simulate's run (and
    of the comparison) at the plotted samples, also after a rerun and after it was hidden."""
    doc = _doc()
    log, cmp_log = doc.get_model_by_name("log_data"), doc.get_model_by_name("compare_log_data")
    assert log.data["t"].size == 0  # hidden at first: nothing sent to it
    doc.get_model_by_name("log_scale").active = True
    _set(doc, "gain_alpha3", 1.4)
    _set(doc, "compare", "ctc")
    doc.get_model_by_name("log_scale").active = False
    _set(doc, "gain_alpha3", 0.8)  # a run while it is hidden ...
    doc.get_model_by_name("log_scale").active = True  # ... is there once it is shown again
    assert doc.get_model_by_name("plot_error_log").visible and not doc.get_model_by_name("plot_error").visible
    res, ref = _run("ftnsm", {"alpha3": 0.8}), _run("ctc", {})
    k = doc.get_model_by_name("main_data").data["k"]
    kc = doc.get_model_by_name("compare_data").data["k"]
    np.testing.assert_array_equal(log.data["t"], res.t[k])
    np.testing.assert_array_equal(cmp_log.data["t"], ref.t[kc])
    for i in range(2):
        np.testing.assert_array_equal(log.data[f"abs_e{i + 1}"], np.abs(res.error[k, i]))
        np.testing.assert_array_equal(cmp_log.data[f"abs_e{i + 1}"], np.abs(ref.error[kc, i]))
    fig = doc.get_model_by_name("plot_error_log")
    assert {r.data_source.name for r in fig.renderers} == {"log_data", "compare_log_data"}
    _set(doc, "gain_varphi", 1.5)  # a bad gain empties the log plot too
    assert log.data["t"].size == 0 and log.data["abs_e1"].size == 0


def _click_event(model):
    from bokeh.events import ButtonClick

    return ButtonClick(model)


# ---- a robot page (explore --robot) -----------------------------------------------------------------
@pytest.mark.skipif(importlib.util.find_spec("pinocchio") is None, reason="needs the robots extra (Pinocchio)")
def test_robot_page_has_a_line_and_a_metrics_column_per_joint_and_reruns():
    spec = RobotSpec("panda", mass_error=0.2)
    base = ExploreConfig(robot=spec, disturbance_scale=0.5, t_final=0.2)
    doc = _doc(base)
    s = robots.robot_case("panda", mass_error=0.2, disturbance_scale=0.5)
    n = s.plant.n_dof
    assert n == 7

    def drawn(fig, source):
        return sorted(r.glyph.y for r in doc.get_model_by_name(fig).renderers
                      if r.data_source is doc.get_model_by_name(source))

    assert drawn("plot_error", "main_data") == sorted(f"e{i + 1}" for i in range(n))
    assert drawn("plot_torque", "main_data") == sorted(f"tau{i + 1}" for i in range(n))
    assert drawn("plot_torque", "compare_data") == sorted(f"tau{i + 1}" for i in range(n))
    colors = {r.glyph.line_color for r in doc.get_model_by_name("plot_error").renderers
              if r.data_source is doc.get_model_by_name("main_data")}
    assert len(colors) == n  # one colour per joint
    assert sorted(doc.get_model_by_name("metrics_values").data) == sorted(
        [f"j{i + 1}" for i in range(n)] + [f"c{i + 1}" for i in range(n)])
    assert doc.get_model_by_name("metrics").text.count("<th>joint ") == n
    assert [doc.get_model_by_name(f"q0_{i + 1}").value for i in range(n)] == s.q0.tolist()
    assert doc.get_model_by_name("case").value == "home"
    assert [k for k, _ in doc.get_model_by_name("case").options] == ["home", "custom"]
    assert doc.get_model_by_name("gain_a1[6]") is not None and doc.get_model_by_name("gain_a1[7]") is None

    def direct(settings, q0=s.q0):
        return simulate(s.plant, make_controller("ftnsm", s.model, settings), s.reference, q0=q0, dq0=s.dq0,
                        t_final=0.2, dt=paper.DT, disturbance=s.disturbance)

    # a gain change reruns: the plotted samples and the metrics are simulate's for the robot setup
    _set(doc, "gain_alpha3", 2.0)
    res = direct({"alpha3": 2.0})
    main = doc.get_model_by_name("main_data").data
    for i in range(n):
        np.testing.assert_array_equal(main[f"e{i + 1}"], res.error[main["k"], i])
        np.testing.assert_array_equal(main[f"tau{i + 1}"], res.tau[main["k"], i])
    shown = doc.get_model_by_name("metrics_values").data
    conv = metrics.convergence_time(res, [0.01, 0.001])  # rows 2, 3 (the 5-30 s rows are empty in 0.2 s)
    for row in (2, 3):
        np.testing.assert_array_equal([shown[f"j{i + 1}"][row] for i in range(n)], conv[row - 2])
    assert np.isnan([shown[f"j{i + 1}"][0] for i in range(n)]).all()
    _, total = theorem1_bound(make_controller("ftnsm", s.model, {"alpha3": 2.0}).gains, n)
    assert f"{total:.3f} s" in doc.get_model_by_name("bound").text
    assert doc.get_model_by_name("command").value == ("fixedtime simulate --controller ftnsm --robot panda "
                                                      "--mass-error 0.2 --disturbance 0.5 --t-final 0.2 "
                                                      "--set alpha3=2.0")
    # a comparison fills the compare columns; a custom start is noted under the command
    _set(doc, "compare", "ctc")
    assert "compare 7" in doc.get_model_by_name("metrics").text
    _set(doc, "case", "custom")
    _set(doc, "q0_4", -2.0)
    assert "home posture" in doc.get_model_by_name("command_note").text
    q0 = s.q0.copy()
    q0[3] = -2.0
    res = direct({"alpha3": 2.0}, q0=q0)
    main = doc.get_model_by_name("main_data").data
    np.testing.assert_array_equal(main["e4"], res.error[main["k"], 3])


@pytest.mark.parametrize("name, value", [("controller", "nosuch"), ("case", "7"), ("case", "abc"),
                                         ("control_period", "-5 ms"), ("compare", "nosuch"),
                                         ("option_uv", "bogus")])
def test_a_choice_no_click_can_make_is_refused_and_the_page_keeps_working(name, value):
    """A Select's value reaches the server as any string: one that is not among its options
    (a crafted message) puts the select back and reruns nothing; the page then still runs."""
    doc = _doc()
    _flush(doc)
    sel = doc.get_model_by_name(name)
    before = sel.value
    k_before = doc.get_model_by_name("main_data").data["k"].copy()
    sel.value = value
    assert sel.value == before
    _flush(doc)
    assert doc.get_model_by_name("error").text == ""
    np.testing.assert_array_equal(doc.get_model_by_name("main_data").data["k"], k_before)
    _set(doc, "gain_alpha3", 1.3)  # and the next real input runs as usual
    assert doc.get_model_by_name("error").text == ""
    assert "run #" in doc.get_model_by_name("status").text
