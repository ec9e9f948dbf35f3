"""The explorer's Bokeh document driven from Python (no browser): inputs, reruns, pin/compare."""

import numpy as np
import pytest

pytest.importorskip("bokeh")

from bokeh.document import Document

from fixedtime import paper
from fixedtime.controllers.factory import make_controller
from fixedtime.explore.app import envelope_indices, make_document
from fixedtime.simulate import simulate


def _doc():
    doc = Document()
    make_document(doc)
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


def _click_event(model):
    from bokeh.events import ButtonClick

    return ButtonClick(model)
