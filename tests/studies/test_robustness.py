"""Saturation, measurement noise, sampled control, model error and the
``fixedtime robustness`` command (issue 7)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy import stats

from fixedtime import (ComputedTorque, CTCGains, AdaptiveFTNSM, ANFTSMC, ConstantReference, NLinkPlanarArm,
                       TwoLinkArm, paper, simulate, simulate_batch)
from fixedtime._engine import gaussian
from fixedtime.cli import main
from fixedtime.metrics import rms_error

T = 2.0  # short horizons keep the file well under a minute


@pytest.fixture(scope="module")
def case1():
    return paper.paper_case(1)


def run(setup, ctrl, **kw):
    kw.setdefault("t_final", T)
    return simulate(setup.plant, ctrl, setup.reference, q0=setup.q0, dq0=setup.dq0,
                    disturbance=setup.disturbance, **kw)


def same(a, b):
    for name in ("t", "q", "dq", "tau", "controller_state"):
        if not np.array_equal(getattr(a, name), getattr(b, name)):
            return False
    return a.status == b.status


def controllers(model):
    return [ComputedTorque(model=model), ANFTSMC(model=model), AdaptiveFTNSM(model=model),
            AdaptiveFTNSM(model=model, j_coeff="printed")]


# ---------------------------------------------------------------------------
# saturation
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("hold", ["stage", "zoh"])
def test_applied_torque_never_exceeds_the_limits_and_is_the_clipped_command(case1, hold):
    lim = np.array([25.0, 8.0])
    ctrl = ComputedTorque(model=case1.model)
    res = run(case1, ctrl, torque_limit=lim, hold=hold)
    assert res.ok
    assert (np.abs(res.tau) <= lim).all()
    # the limit is really active (not a vacuous bound) on both joints
    assert (np.abs(res.tau) == lim).any(axis=0).all()
    # CTC has no state: the recorded torque is the clipped law at the recorded state
    for k in range(0, res.t.size - 1, 97):
        cmd, _ = ctrl.output(res.t[k], res.q[k], res.dq[k], case1.reference(res.t[k]))
        np.testing.assert_allclose(res.tau[k], np.clip(cmd, -lim, lim), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("i", range(4))
def test_limits_above_the_peak_equal_the_unsaturated_run_exactly(case1, i):
    ctrl = controllers(case1.model)[i]
    # zoh: every applied torque is a recorded sample, so the recorded peak is the peak
    free = run(case1, ctrl, hold="zoh")
    peak = np.abs(free.tau).max(axis=0)
    for aw in ("none", "freeze"):
        capped = run(case1, ctrl, hold="zoh", torque_limit=1.0001 * peak, anti_windup=aw)
        assert same(free, capped), (i, aw)
    assert not same(free, run(case1, ctrl, hold="zoh", torque_limit=0.95 * peak))
    # stage: the intermediate RK stages are not recorded and may exceed the sampled
    # peak, so allow a margin
    free = run(case1, ctrl)
    capped = run(case1, ctrl, torque_limit=3.0 * np.abs(free.tau).max(axis=0))
    assert same(free, capped)


def test_freeze_stops_the_adaptation_exactly_while_saturated(case1):
    ctrl = AdaptiveFTNSM(model=case1.model)
    kw = dict(torque_limit=30.0, hold="zoh", t_final=3.0)
    frz = run(case1, ctrl, anti_windup="freeze", **kw)
    non = run(case1, ctrl, anti_windup="none", **kw)
    sat = (np.abs(frz.tau[:-1]) >= 30.0).any(axis=1)
    assert sat.sum() > 100 and (~sat).sum() > 100
    dx = np.diff(frz.controller_state, axis=0)
    assert (dx[sat] == 0.0).all()
    assert (np.abs(dx[~sat]).max(axis=1) > 0).mean() > 0.5
    sat_n = (np.abs(non.tau[:-1]) >= 30.0).any(axis=1)
    assert (np.abs(np.diff(non.controller_state, axis=0)[sat_n]).max(axis=1) > 0).mean() > 0.5


# ---------------------------------------------------------------------------
# measurement noise
# ---------------------------------------------------------------------------

def test_noise_same_seed_identical_different_seed_differs(case1):
    ctrl = AdaptiveFTNSM(model=case1.model)
    kw = dict(noise_q=1e-3, noise_dq=(1e-2, 2e-2), quantization=1e-4)
    a = run(case1, ctrl, seed=7, **kw)
    b = run(case1, ctrl, seed=7, **kw)
    c = run(case1, ctrl, seed=8, **kw)
    assert same(a, b)
    assert not np.array_equal(a.tau, c.tau)
    assert not np.array_equal(a.q, c.q)


@pytest.mark.parametrize("i", range(4))
def test_zero_noise_equals_the_noiseless_run_exactly(case1, i):
    ctrl = controllers(case1.model)[i]
    clean = run(case1, ctrl)
    zero = run(case1, ctrl, noise_q=[0.0, 0.0], noise_dq=0.0, quantization=0.0, seed=12345)
    assert same(clean, zero)


def test_zero_std_on_one_quantity_leaves_it_exact(case1):
    # noise on dq only: with std_q = 0 the measured q must be exactly q (no 0 * g residue)
    ctrl = ComputedTorque(model=case1.model)
    a = run(case1, ctrl, noise_dq=1e-2, seed=3)
    b = run(case1, ctrl, noise_q=0.0, noise_dq=1e-2, seed=3)
    assert same(a, b)


def _recover_noise(std_q=0.0, std_dq=0.0, seed=0, t_final=20.0):
    """Noise seen by the controller, recovered exactly from a loop whose torque is
    affine in the measurement: one link, no gravity, CTC form torque_pd with a
    constant reference, tau = -Kp (q_m - q_d) - Kd dq_m."""
    arm = NLinkPlanarArm((1.0,), (0.5,), (0.2,), g=0.0)
    Kp, Kd = 3.0, 2.0
    ctrl = ComputedTorque(model=arm, gains=CTCGains(Kp=Kp, Kd=Kd), form="torque_pd")
    ref = ConstantReference((0.3,))
    res = simulate(arm, ctrl, ref, q0=[0.0], t_final=t_final, dt=1e-3, hold="zoh",
                   noise_q=std_q, noise_dq=std_dq, seed=seed)
    assert res.ok
    clean = -Kp * (res.q[:, 0] - 0.3) - Kd * res.dq[:, 0]
    # the law itself, evaluated independently at one sample
    tau0, _ = ctrl.output(0.0, res.q[0], res.dq[0], ref(0.0))
    assert tau0[0] == pytest.approx(clean[0], rel=1e-12)
    return res.tau[:, 0] - clean, Kp, Kd


@pytest.mark.parametrize("std_q,std_dq", [(2e-3, 0.0), (0.0, 5e-2)])
def test_measured_noise_statistics_match_the_requested_std(std_q, std_dq):
    dtau, Kp, Kd = _recover_noise(std_q, std_dq, seed=11)
    noise = -dtau / (Kp if std_q else Kd)
    std = std_q or std_dq
    N = noise.size
    assert abs(noise.mean()) < 4 * std / math.sqrt(N)
    assert noise.std() == pytest.approx(std, rel=4 / math.sqrt(2 * N))
    assert stats.kstest(noise / std, "norm").pvalue > 1e-3
    # white: lag-1 autocorrelation ~ 0
    assert abs(np.corrcoef(noise[1:], noise[:-1])[0, 1]) < 4 / math.sqrt(N)


def test_noise_streams_of_q_dq_and_seeds_are_independent():
    nq, Kp, Kd = _recover_noise(std_q=1e-3, seed=5, t_final=10.0)
    ndq, _, _ = _recover_noise(std_dq=1e-3, seed=5, t_final=10.0)
    nq2, _, _ = _recover_noise(std_q=1e-3, seed=6, t_final=10.0)
    N = nq.size
    assert abs(np.corrcoef(nq, ndq)[0, 1]) < 4 / math.sqrt(N)
    assert abs(np.corrcoef(nq, nq2)[0, 1]) < 4 / math.sqrt(N)


def test_counter_based_generator_is_standard_normal_and_independent():
    N = 40000
    draw = lambda seed, j, s: np.array([gaussian(seed, k, j, s) for k in range(N)])  # noqa: E731
    base = draw(0, 0, 0)
    assert abs(base.mean()) < 4 / math.sqrt(N)
    assert base.std() == pytest.approx(1.0, rel=4 / math.sqrt(2 * N))
    assert stats.kstest(base, "norm").pvalue > 1e-3
    assert abs(stats.skew(base)) < 4 * math.sqrt(6 / N)
    assert abs(stats.kurtosis(base)) < 4 * math.sqrt(24 / N)
    for other in (draw(1, 0, 0), draw(0, 1, 0), draw(0, 0, 1), draw(2**40 + 1, 0, 0)):
        assert abs(np.corrcoef(base, other)[0, 1]) < 4 / math.sqrt(N)
        assert not np.array_equal(base, other)
    # a pure function of its arguments
    assert gaussian(3, 17, 1, 1) == gaussian(3, 17, 1, 1)


def test_quantization_rounds_the_measured_position():
    res_q = 0.01
    arm = NLinkPlanarArm((1.0,), (0.5,), (0.2,), g=0.0)
    ctrl = ComputedTorque(model=arm, gains=CTCGains(Kp=3.0, Kd=2.0), form="torque_pd")
    res = simulate(arm, ctrl, ConstantReference((0.3,)), q0=[0.0], t_final=3.0, hold="zoh",
                   quantization=res_q)
    qm = (res.tau[:, 0] + 2.0 * res.dq[:, 0]) / -3.0 + 0.3
    np.testing.assert_allclose(qm, res_q * np.floor(res.q[:, 0] / res_q + 0.5), atol=1e-12)


# ---------------------------------------------------------------------------
# sampled control
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("i", range(4))
def test_control_period_of_one_step_without_delay_equals_zoh(case1, i):
    ctrl = controllers(case1.model)[i]
    for extra in ({}, dict(noise_q=1e-3, seed=4, torque_limit=40.0)):
        a = run(case1, ctrl, control_period=1e-3, **extra)
        b = run(case1, ctrl, hold="zoh", **extra)
        assert same(a, b)


def test_control_period_holds_the_torque_and_delay_shifts_it_by_one_period(case1):
    ctrl = ComputedTorque(model=case1.model)
    P = 5
    res = run(case1, ctrl, control_period=P * 1e-3)
    ticks = np.arange(0, res.t.size - 1, P)
    for k in ticks[:50]:
        blk = res.tau[k:k + P]
        assert (blk == blk[0]).all()
        cmd, _ = ctrl.output(res.t[k], res.q[k], res.dq[k], case1.reference(res.t[k]))
        np.testing.assert_allclose(res.tau[k], cmd, rtol=1e-12, atol=1e-9)
    dly = run(case1, ctrl, control_period=P * 1e-3, delay=True)
    assert (dly.tau[:P] == 0.0).all()  # nothing computed yet in the first period
    for k in ticks[1:50]:
        cmd, _ = ctrl.output(dly.t[k - P], dly.q[k - P], dly.dq[k - P], case1.reference(dly.t[k - P]))
        np.testing.assert_allclose(dly.tau[k], cmd, rtol=1e-12, atol=1e-9)


# ---------------------------------------------------------------------------
# parameter uncertainty
# ---------------------------------------------------------------------------

def test_scaled_plant_and_cli_scale_set_true_parameters_against_the_nominal():
    from fixedtime.commands._run_options import scaled_true_plant

    nom = TwoLinkArm.paper_nominal()
    s = nom.scaled(m1=2.0, J2=0.5)
    assert (s.params.m1, s.params.m2, s.params.J1, s.params.J2) == (1.0, 1.5, 5.0, 2.5)
    true = scaled_true_plant(TwoLinkArm.paper_true(), nom, ["m2=2", "J1 = 1.5"])
    # named parameters: factor x nominal; the others keep the true plant's value
    assert (true.params.m1, true.params.m2, true.params.J1, true.params.J2) == (0.6, 3.0, 7.5, 6.0)
    # the paper's true plant is 1.2 x nominal in every parameter
    p12 = scaled_true_plant(nom, nom, [f"{p}=1.2" for p in ("m1", "m2", "J1", "J2")]).params
    np.testing.assert_allclose(p12.as_array(), TwoLinkArm.paper_true().params.as_array(), rtol=1e-15)


def test_batch_over_scaled_plants_matches_single_runs(case1):
    ctrl = ComputedTorque(model=case1.model)
    plants = [case1.model.scaled(m1=s, m2=s) for s in (0.5, 2.0)]
    br = simulate_batch(plants, ctrl, case1.reference, q0=np.tile(case1.q0, (2, 1)), t_final=T,
                        disturbance=case1.disturbance, window=(1.0, T))
    for b, p in enumerate(plants):
        r = simulate(p, ctrl, case1.reference, q0=case1.q0, t_final=T, disturbance=case1.disturbance)
        np.testing.assert_allclose(br.rms_error[b], rms_error(r, window=(1.0, T)), rtol=1e-12)


# ---------------------------------------------------------------------------
# the command
# ---------------------------------------------------------------------------

def test_robustness_quick_writes_figures_csv_and_a_summary_with_computed_numbers(tmp_path, capsys):
    out = tmp_path / "rob"
    assert main(["robustness", "--quick", "--out", str(out)]) == 0
    log = capsys.readouterr().out
    assert "[robustness]" in log and "done in" in log
    from fixedtime.studies.robustness import FACTORS

    for key in FACTORS:
        png = out / f"robustness_{key}.png"
        assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "ROBUSTNESS.md").read_text()
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no temp files left
    # the baseline numbers in the summary are those of an independent run
    s = paper.paper_case(1)
    for label, ctrl in zip(("CTC", "ANFTSMC", "FTNSM", "FTNSM printed"), controllers(s.model)):
        r = run(s, ctrl, t_final=3.0)
        rms = float(np.linalg.norm(rms_error(r, window=(1.0, 3.0))))
        peak = float(np.abs(r.tau).max())
        m = re.search(rf"^\| {re.escape(label)} \| ok \| ([^|]+) \| ([^|]+) \|", md, re.M)
        assert m, label
        assert float(m.group(1)) == pytest.approx(rms, rel=2e-3)
        assert float(m.group(2)) == pytest.approx(peak, rel=2e-3)
    # the torque sweep reaches failure: 3 N m cannot hold the arm against gravity (~24 N m at joint 1)
    assert re.search(r"- CTC: degraded from \d+ N m; fails from \d+ N m", md)
    rows = (out / "rows.csv").read_text().splitlines()
    assert rows[0].startswith("factor,series,value,variant")
    assert len(rows) > 50


def test_robustness_unwritable_output_fails_before_computing(tmp_path, monkeypatch, capsys):
    import fixedtime.studies.robustness as R

    def boom(*a, **k):
        raise AssertionError("computed before checking the output folder")

    monkeypatch.setattr(R, "run", boom)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["robustness", "--quick", "--out", str(blocker / "sub")]) == 2
    assert "cannot write to output folder" in capsys.readouterr().err


def test_robustness_hf_is_the_metrics_definition_on_a_known_signal():
    """The sweep rows take HF from metrics.high_frequency_rms (no second definition):
    a 2 Hz tone plus a 100 Hz tone of amplitude 0.5 gives 0.5 / sqrt(2) above 20 Hz,
    a constant gives 0; the row value is the norm over the joints."""
    from fixedtime import metrics as M
    from fixedtime.studies import robustness as R

    assert not hasattr(R, "hf_rms")
    t = np.arange(0, 10.0 + 1e-9, 1e-3)
    tau = np.stack([3.0 * np.sin(2 * np.pi * 2 * t) + 0.5 * np.sin(2 * np.pi * 100 * t),
                    np.full_like(t, 7.0)], axis=1)
    hf = M.high_frequency_rms(M.trace(t, tau), R.HF_CUTOFF, (0.0, 10.0))
    assert hf[0] == pytest.approx(0.5 / math.sqrt(2), rel=2e-3)
    assert hf[1] == pytest.approx(0.0, abs=1e-9)
    assert R.REDUCERS["hf"] == "norm"
    assert M.reduce_joints(hf, R.REDUCERS["hf"]) == pytest.approx(math.hypot(*hf))


def test_robustness_rows_state_their_reducers(tmp_path):
    """ROBUSTNESS.md names the reducer over joints of every column."""
    from fixedtime.studies import robustness as R

    cfg = R.SweepConfig(t_final=1.0, window=(0.5, 1.0), seeds=1, factors=("quantization",), quantization=(1e-3,))
    data = R.run(cfg)
    # the row numbers are the metrics' reducers applied to the batch's per-joint values
    b = [r for r in data.rows if r["factor"] == "baseline" and r["variant"] == "FTNSM"][0]
    assert b["rms"] == pytest.approx(math.hypot(*b["rms_joints"]), rel=1e-12)
    files = R.write(data, tmp_path)
    md = (tmp_path / "ROBUSTNESS.md").read_text()
    assert "Reducers over joints: rms norm, peak max, tv max, hf norm." in md
    assert {p.name for p in files} == {"rows.csv", "robustness_quantization.png", "robustness_quantization.pdf",
                                       "ROBUSTNESS.md"}                  # the default formats: png, pdf
    files = R.write(data, tmp_path / "svg", formats="svg")
    assert {p.name for p in files} == {"rows.csv", "robustness_quantization.svg", "ROBUSTNESS.md"}
