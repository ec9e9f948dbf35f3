"""Result.to_pandas / to_timeresponse and BatchResult.to_pandas against the arrays they come from."""

import math

import numpy as np
import pytest

pd = pytest.importorskip("pandas")

from fixedtime import metrics, paper
from fixedtime.batch import simulate_batch
from fixedtime.controllers.factory import make_controller
from fixedtime.interop import batch_to_pandas, result_to_pandas
from fixedtime.simulate import simulate

T = 2.0


def _run(name="ftnsm", case=1, **kw):
    s = paper.paper_case(case)
    ctrl = make_controller(name, s.model, {})
    return simulate(s.plant, ctrl, s.reference, q0=s.q0, dq0=s.dq0, t_final=T, dt=1e-3,
                    disturbance=s.disturbance, **kw)


@pytest.fixture(scope="module")
def ftnsm_run():
    return _run("ftnsm")


def test_result_to_pandas_columns_and_values(ftnsm_run):
    res = ftnsm_run
    df = res.to_pandas()
    assert df.index.name == "t"
    np.testing.assert_array_equal(df.index.to_numpy(), res.t)
    expect = ["q1", "q2", "dq1", "dq2", "q_ref1", "q_ref2", "dq_ref1", "dq_ref2", "e1", "e2",
              "tau1", "tau2", "h1_hat", "h2_hat", "sigma_norm"]
    assert list(df.columns) == expect
    for i in range(2):
        np.testing.assert_array_equal(df[f"q{i + 1}"], res.q[:, i])
        np.testing.assert_array_equal(df[f"dq{i + 1}"], res.dq[:, i])
        np.testing.assert_array_equal(df[f"q_ref{i + 1}"], res.q_ref[:, i])
        np.testing.assert_array_equal(df[f"dq_ref{i + 1}"], res.dq_ref[:, i])
        np.testing.assert_array_equal(df[f"tau{i + 1}"], res.tau[:, i])
        np.testing.assert_array_equal(df[f"e{i + 1}"], res.q[:, i] - res.q_ref[:, i])
    np.testing.assert_array_equal(df["h1_hat"], res.controller_state[:, 0])
    np.testing.assert_array_equal(df["h2_hat"], res.controller_state[:, 1])
    np.testing.assert_array_equal(df["sigma_norm"], res.sigma_norm)
    assert df.attrs["status"] == "ok" and df.attrs["settings"]["controller"] == "ftnsm"
    # an independent number from the frame: the RMS error over [1, 2] s equals the metrics function's
    w = df.loc[1.0 - 1e-12:2.0, ["e1", "e2"]]
    np.testing.assert_allclose(np.sqrt((w ** 2).mean()).to_numpy(), metrics.rms_error(res, (1.0, 2.0)), rtol=1e-12)


def test_result_to_pandas_other_controllers():
    ctc = _run("ctc").to_pandas()
    assert "sigma_norm" not in ctc.columns and not any(c.startswith("xc") for c in ctc.columns)
    an = _run("anftsmc")
    df = an.to_pandas()
    labels = ["b0_hat1", "b0_hat2", "b1_hat1", "b1_hat2", "b2_hat1", "b2_hat2"]
    assert all(c in df.columns for c in labels)
    np.testing.assert_array_equal(df[labels].to_numpy(), an.controller_state)


def test_result_to_pandas_diverged_run_keeps_its_samples():
    s = paper.paper_case(1)
    ctrl = make_controller("anftsmc", s.model, {"sign_convention": "printed"})
    res = simulate(s.plant, ctrl, s.reference, q0=s.q0, t_final=T, dt=1e-3, disturbance=s.disturbance, bound=50.0)
    assert res.status == "diverged"
    df = res.to_pandas()
    assert len(df) == res.t.size and df.attrs["status"] == "diverged" and "diverged" in df.attrs["message"]


def test_to_pandas_rejects_other_objects():
    with pytest.raises(TypeError, match="res must be a fixedtime Result"):
        result_to_pandas({"t": [0.0]})
    with pytest.raises(TypeError, match="batch must be a fixedtime BatchResult"):
        batch_to_pandas([1, 2])


def test_batch_to_pandas_rows_match_single_runs():
    s = paper.paper_case(1)
    ctrl = make_controller("ftnsm", s.model, {})
    Q0 = np.array([paper.CASES[c] for c in (1, 2, 3)])
    b = simulate_batch(s.plant, ctrl, s.reference, q0=Q0, t_final=T, dt=1e-3, disturbance=s.disturbance,
                       window=(1.0, T))
    df = b.to_pandas(q0=Q0, case=np.array([1, 2, 3]))
    assert df.index.name == "run" and len(df) == 3
    for col in ("status", "t_stop", "rms_error1", "rms_error2", "max_error1", "effort2", "peak_tau1", "tv_tau2",
                "sigma_time", "convergence_time_0.01_1", "controller", "j_coeff", "gain_Theta1", "gain_a1",
                "dt", "t_final", "hold", "torque_limit1", "q01", "q02", "case"):
        assert col in df.columns, col
    assert "plant" not in df.columns
    assert (df["controller"] == "ftnsm").all() and (df["gain_Theta1"] == 9).all()
    np.testing.assert_array_equal(df[["q01", "q02"]].to_numpy(), Q0)
    np.testing.assert_array_equal(df[["rms_error1", "rms_error2"]].to_numpy(), b.rms_error)
    k = b.tolerances.index(0.01)
    np.testing.assert_array_equal(df[["convergence_time_0.01_1", "convergence_time_0.01_2"]].to_numpy(),
                                  b.convergence_time[:, k, :])
    # independent: each row's RMS error equals the metrics function on the same run simulated alone
    for c in (1, 2, 3):
        res = _run("ftnsm", case=c)
        row = df.loc[c - 1]
        np.testing.assert_allclose([row["rms_error1"], row["rms_error2"]], metrics.rms_error(res, (1.0, T)),
                                   rtol=1e-9)
        np.testing.assert_allclose([row["peak_tau1"], row["peak_tau2"]], metrics.peak_torque(res), rtol=1e-12)
    with pytest.raises(ValueError, match="per-run column 'q0'"):
        b.to_pandas(q0=Q0[:2])


def test_result_to_timeresponse_values_and_plot(ftnsm_run):
    ct = pytest.importorskip("control")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = ftnsm_run
    tr = res.to_timeresponse()
    assert isinstance(tr, ct.TimeResponseData)
    np.testing.assert_array_equal(tr.time, res.t)
    assert tr.outputs.shape == (2, res.t.size)  # time on the last axis
    np.testing.assert_array_equal(tr.outputs, res.q.T)
    np.testing.assert_array_equal(tr.inputs, res.tau.T)
    np.testing.assert_array_equal(tr.states, np.concatenate([res.q, res.dq, res.controller_state], axis=1).T)
    assert tr.output_labels == ["q1", "q2"] and tr.input_labels == ["tau1", "tau2"]
    assert tr.state_labels == ["q1", "q2", "dq1", "dq2", "h1_hat", "h2_hat"]
    assert tr.success
    np.testing.assert_array_equal(tr.params["q_ref"], res.q_ref.T)
    # python-control's own tools take it: the pandas view it builds holds the same numbers
    tdf = tr.to_pandas()
    np.testing.assert_array_equal(tdf["tau2"].to_numpy(), res.tau[:, 1])
    cplt = tr.plot()
    fig = plt.gcf()
    # one axes per output and per input, each with one line of length N
    lines = [ln for ax in fig.axes for ln in ax.get_lines() if len(ln.get_xdata()) == res.t.size]
    ys = [np.asarray(ln.get_ydata()) for ln in lines]
    assert any(np.array_equal(y, res.q[:, 0]) for y in ys)
    assert any(np.array_equal(y, res.tau[:, 1]) for y in ys)
    plt.close("all")
    assert cplt is not None


def test_timeresponse_of_diverged_run_reports_failure():
    pytest.importorskip("control")
    s = paper.paper_case(1)
    ctrl = make_controller("anftsmc", s.model, {"sign_convention": "printed"})
    res = simulate(s.plant, ctrl, s.reference, q0=s.q0, t_final=T, dt=1e-3, disturbance=s.disturbance, bound=50.0)
    tr = res.to_timeresponse()
    assert tr.success is False and "diverged" in tr.message
    assert tr.outputs.shape == (2, res.t.size) and math.isfinite(tr.time[-1])


def test_docs_snippet_runs():
    """The pandas / python-control example of docs/explore.md runs as written."""
    pytest.importorskip("control")
    import re
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    text = (Path(__file__).resolve().parents[1] / "docs" / "explore.md").read_text()
    blocks = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "to_timeresponse" in b]
    assert len(blocks) == 1
    ns = {}
    exec(compile(blocks[0], "docs/explore.md", "exec"), ns)
    assert ns["tr"].outputs.shape == (2, 5001)
    assert list(ns["runs"]["q01"]) == [v[0] for v in paper.CASES.values()]
    assert (ns["runs"]["status"] == "ok").all()
    plt.close("all")


def test_simulate_cli_writes_csv_that_reads_back_the_npz_bit_for_bit(tmp_path):
    from fixedtime.cli import main
    from fixedtime.interop import state_labels

    assert main(["simulate", "--controller", "ftnsm", "--t-final", "0.5", "--out", str(tmp_path / "r.npz")]) == 0
    assert main(["simulate", "--controller", "ftnsm", "--t-final", "0.5", "--out", str(tmp_path / "r.csv")]) == 0
    ref = np.load(tmp_path / "r.npz")
    lines = (tmp_path / "r.csv").read_text().splitlines()
    assert lines[0].startswith("# result: ") and lines[1].startswith("# settings: ")  # the run's status first
    header = lines[2].split(",")
    data = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=3)
    assert header[:3] == ["t", "q1", "q2"] and data.shape == (ref["t"].size, len(header))
    col = {name: data[:, i] for i, name in enumerate(header)}
    np.testing.assert_array_equal(col["t"], ref["t"])
    for k, name in enumerate(("q", "dq", "q_ref", "dq_ref", "tau")):
        for j in range(2):
            np.testing.assert_array_equal(col[f"{name}{j + 1}"], ref[name][:, j])
    for j, name in enumerate(state_labels("ftnsm", 2, ref["controller_state"].shape[1])):
        np.testing.assert_array_equal(col[name], ref["controller_state"][:, j])
    np.testing.assert_array_equal(col["e1"], ref["q"][:, 0] - ref["q_ref"][:, 0])
