"""The sampled and physical parts of the certificate: the radius bisection against
a brute-force grid of independent single runs, known answers (a linear loop that
is stable / unstable at every radius), peak torques against simulate(), and the
three-part CERTIFICATE.md and its CLI flags."""

from __future__ import annotations

import numpy as np
import pytest

from fixedtime import paper, simulate
from fixedtime.cli import main
from fixedtime.controllers.factory import make_controller
from fixedtime.studies.certify import CertifySettings, certify
from fixedtime.studies.certify.write import _part_figures
from fixedtime.studies.certify.sampled import WINDOW_FRACTION, peak_torque_grid, ray_directions, survivable_radius

DT = 1e-3
T_FINAL = 2.0
TOL = 0.1


def _single(x, dt=DT, t_final=T_FINAL, controller=None, hold="zoh", **opts):
    """One run with simulate() from the stacked error x = (e0, de0): (converged, peak |tau|)."""
    setup = paper.paper_case(1)
    ctrl = controller or make_controller("ftnsm", setup.model, {"surface": "ftnsm"})
    qd, dqd, _ = setup.reference(0.0)
    if hold == "zoh":
        opts["control_period"] = dt
    r = simulate(setup.plant, ctrl, setup.reference, q0=qd + x[:2], dq0=dqd + x[2:], t_final=t_final, dt=dt,
                 hold=hold, disturbance=setup.disturbance, bound=1e4, **opts)
    if not r.ok:
        return False, np.inf
    late = r.t >= (1.0 - WINDOW_FRACTION) * t_final - 1e-12
    err = np.abs(r.q - r.q_ref)[late].max()
    return bool(err <= TOL), float(np.abs(r.tau).max())


def test_bisection_agrees_with_a_brute_force_grid_of_single_runs():
    d = ray_directions(2, seed=11)
    res = survivable_radius(d, dt=DT, t_final=T_FINAL, tol=TOL, r_lo=0.1, r_hi=30.0, iters=12)
    assert (res["bracket"] == "inside").all()
    grid = np.logspace(-1, np.log10(30.0), 14)
    for j in range(d.shape[0]):
        flags = np.array([_single(r * d[j])[0] for r in grid])
        # this small case satisfies the interval assumption on the grid: converge ... converge, fail ... fail
        first_fail = int(np.argmin(flags))
        assert flags[0] and not flags[first_fail] and not flags[first_fail:].any(), flags
        r_conv, r_fail = grid[first_fail - 1], grid[first_fail]
        lo, hi = res["lo"][j], res["hi"][j]
        # the bisected radius lies between the last converging and the first failing grid radius
        assert r_conv < hi and lo < r_fail, (j, r_conv, lo, hi, r_fail)
        assert lo == res["radius"][j] and hi / lo < 1.01
        # and its own bracket ends, rerun independently, converge / fail
        ok_lo, peak_lo = _single(lo * d[j])
        assert ok_lo and not _single(hi * d[j])[0]
        assert res["peak_torque"][j] == pytest.approx(peak_lo, rel=1e-12)


def _zoh_spectral_radius(kp, kd, h):
    """Spectral radius of the double integrator e'' = u under u = -kp e - kd e' held over h (exact ZOH)."""
    A = np.array([[1.0, h], [0.0, 1.0]])
    B = np.array([[h * h / 2.0], [h]])
    return float(np.abs(np.linalg.eigvals(A - B @ np.array([[kp, kd]]))).max())


def test_known_answers_above_and_below_the_bracket():
    # CTC makes the error dynamics a (nearly) linear double integrator: its sampled stability does
    # not depend on the radius. Stable at the default gains -> converges from the top of the bracket;
    # unstable at a huge Kd -> fails from the bottom of it.
    d = ray_directions(3, seed=2)
    assert _zoh_spectral_radius(200.0, 20.0, DT) < 1.0
    above = survivable_radius(d, dt=DT, config="ctc", t_final=2.0, tol=TOL, r_lo=0.01, r_hi=100.0, iters=3)
    assert list(above["bracket"]) == ["above"] * 3
    assert np.isnan(above["radius"]).all() and (above["lo"] == 100.0).all() and np.isinf(above["hi"]).all()
    assert above["runs"] == 6  # decided by the two bracket ends, no bisection level ran
    kp, kd = 1e4, 3000.0
    assert _zoh_spectral_radius(kp, kd, DT) > 1.5
    below = survivable_radius(d, dt=DT, config="ctc", controller_settings={"Kp": kp, "Kd": kd}, t_final=0.5,
                              tol=TOL, r_lo=0.01, r_hi=100.0, iters=3)
    assert list(below["bracket"]) == ["below"] * 3
    assert np.isnan(below["radius"]).all() and (below["lo"] == 0).all() and (below["hi"] == 0.01).all()


def test_peak_torque_of_a_ray_equals_a_single_simulate_run():
    d = ray_directions(1, seed=4)
    radii = np.array([0.05, 0.5, 1.5])
    for kw in ({}, {"torque_limit": 60.0}):
        g = peak_torque_grid(d, radii, dt=DT, t_final=T_FINAL, tol=TOL, **kw)
        assert g["converged"].all()
        for k, r in enumerate(radii):
            ok, peak = _single(r * d[0], **kw)
            assert ok
            assert g["peak_torque"][0, k] == pytest.approx(peak, rel=1e-12)
            if kw:
                assert peak <= 60.0 + 1e-9
    # the paper's setting (controller at every RK4 stage): simulate's samples hold the step's first stage
    g = peak_torque_grid(d, radii[:1], dt=DT, hold="stage", t_final=T_FINAL, tol=TOL)
    ok, peak = _single(radii[0] * d[0], hold="stage")
    assert g["converged"][0, 0] == ok and g["peak_torque"][0, 0] >= peak - 1e-9


@pytest.mark.parametrize("kw, word", [
    ({"directions": np.zeros((1, 4))}, "directions"), ({"directions": np.ones((2, 3))}, "directions"),
    ({"dt": -1.0}, "dt"), ({"r_lo": 5.0, "r_hi": 1.0}, "r_lo"), ({"iters": -1}, "iters"),
    ({"torque_limit": 0.0}, "torque_limit"), ({"config": "pid"}, "config"), ({"hold": "foh"}, "hold"),
    ({"controller_settings": {"foo": 1}}, "foo")])
def test_bad_arguments_name_themselves(kw, word):
    args = dict(directions=np.ones((1, 4)), dt=DT)
    args.update(kw)
    directions = args.pop("directions")
    with pytest.raises((ValueError, TypeError), match=word):
        survivable_radius(directions, t_final=0.1, iters=0, **args)


def _tiny(**kw):
    base = dict(samples=4, closed_loop_samples=2, t_final=1.0, configs=("ftnsm",), sigma_band=0.5, dt_check_runs=0,
                continuous_samples=0, radius_directions=2, radius_steps=(1e-3, "paper"), radius_iters=2,
                radius_grid=3, radius_t_final=T_FINAL, chunk_size=2)
    base.update(kw)
    return CertifySettings(**base)


def test_certificate_has_three_verdicts_and_the_radius_table(tmp_path):
    s = _tiny()
    cert = certify(tmp_path / "c", settings=s, figures=False)
    text = (tmp_path / "c" / "CERTIFICATE.md").read_text()
    for head in ("### Continuous time", "### Sampled", "### Physical", "| step | directions | min radius | median radius"):
        assert head in text
    # the table's numbers are the data's
    rad = cert.data["sampled_0/radius"]
    assert f"| zoh 1e-03 s | 2 | {np.nanmin(rad):.3g} |" in text
    # the figures of the sampled and physical parts (the others are drawn by test_certify.py's runs)
    files = _part_figures(cert, tmp_path / "c")   # each in the default formats, png and pdf
    assert [f.name for f in files] == ["certify_sampled.png", "certify_sampled.pdf", "certify_physical.png",
                                       "certify_physical.pdf"]
    assert all(f.read_bytes()[:5] == b"%PDF-" for f in files if f.suffix == ".pdf")
    for f in files:
        assert f.stat().st_size > 10_000
    with np.load(tmp_path / "c" / "certificate.npz") as f:
        assert {"sampled_0__radius", "limited_1__bracket", "grid_0__peak_torque", "radius__directions"} <= set(f.files)
        np.testing.assert_array_equal(f["sampled_1__lo"], cert.data["sampled_1/lo"])
    # resume reuses the radius chunks and writes the same report
    again = certify(tmp_path / "c", settings=s, figures=False, resume=True)
    assert again.computed_chunks == 0
    assert (tmp_path / "c" / "CERTIFICATE.md").read_text() == text


@pytest.mark.parametrize("kw, word", [({"radius_steps": (1e-3, "x")}, "radius_steps"),
                                      ({"radius_steps": (5.0,)}, "radius_steps"),
                                      ({"radius_directions": -1}, "radius_directions"),
                                      ({"torque_limit": -3.0}, "torque_limit"),
                                      ({"radius_low": 10.0, "radius_high": 1.0}, "radius_low"),
                                      ({"continuous_samples": 9}, "continuous_samples"),
                                      ({"radius_controller_settings": {"surface": "x"}}, "surface")])
def test_bad_settings_name_the_field(kw, word):
    with pytest.raises(ValueError, match=word):
        _tiny(**kw)


def test_cli_flags_and_bad_values(tmp_path, capsys):
    out = tmp_path / "cli"
    base = ["certify", "--out", str(out), "--samples", "4", "--closed-loop-samples", "2", "--t-final", "1",
            "--configs", "ftnsm", "--executor", "none", "--no-figures", "--sigma-band", "0.5",
            "--continuous-samples", "0"]
    rc = main(base + ["--radius-directions", "2", "--radius-steps", "1e-3,paper", "--radius-iters", "2",
                      "--radius-grid", "3", "--radius-t-final", "2", "--torque-limit", "150",
                      "--radius-set", "theta_switch=element"])
    assert rc == 0
    text = (out / "CERTIFICATE.md").read_text()
    assert "| paper (RK4 0.001 s, stage) | 2 |" in text and "under 150 N m" in text
    with np.load(out / "certificate.npz") as f:
        settings = f["settings"].item()
    assert '"radius_controller_settings": [["theta_switch", "element"]]' in settings
    capsys.readouterr()
    for bad, flag in ((["--radius-steps", "1e-3,fast"], "--radius-steps"), (["--radius-directions", "-2"],
                      "--radius-directions"), (["--torque-limit", "-1"], "--torque-limit"),
                      (["--radius-low", "10", "--radius-high", "1"], "--radius-low"),
                      (["--radius-set", "nosuch=1"], "--radius-set"), (["--radius-iters", "-1"], "--radius-iters")):
        assert main(base + bad) == 2, bad
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and flag in err and "Traceback" not in err, err


def test_remark2_figure_draws_with_too_few_starts_for_a_curve():
    # 3 starts: no bin holds the 5 runs a quantile curve needs, so the log axes get no curve;
    # drawing used to fail with "Data cannot be log-scaled because all values are <= 0"
    import io

    from fixedtime.plotting.certify import plot_certify_remark2
    from fixedtime.studies.certify import SURFACES, bound_lines

    mag = np.array([1e-3, 1.5e-3, 2e-3])
    d = {}
    for surf in SURFACES:
        d[f"reduced_{surf}/time_zero"] = np.array([0.1, 0.2, 0.3])
        d[f"{surf}/conv"] = np.array([[0.0], [0.0], [np.inf]])
        d[f"{surf}/sigma_time"] = np.array([0.0, np.inf, 0.0])
    fig, axes = plot_certify_remark2(mag, mag, d, SURFACES, (0.1,), 1.0, bound_lines(), SURFACES, 0.75)
    fig.savefig(io.BytesIO(), format="png")
    lo, hi = axes[0, 1].get_xlim()
    assert 0 < lo < mag.min() and hi > mag.max()


def test_continuous_part_in_the_certificate(tmp_path):
    # two small starts (|e0|, |de0| <= 1e-2): the continuous closed loop settles at once
    s = _tiny(samples=2, closed_loop_samples=0, configs=(), low=1e-3, high=1e-2, continuous_samples=2,
              continuous_t_final=1.0, radius_directions=0)
    cert = certify(tmp_path / "c", settings=s, figures=False)
    d = cert.data
    from fixedtime.studies.certify.continuous import aggregate, continuous_certificate

    # the chunks hold what the continuous-time API gives for the same starts
    want = continuous_certificate(d["e0"][:2], d["de0"][:2], t_final=1.0, tol=s.converge_tol, norm="max")
    np.testing.assert_array_equal(d["continuous/verdict"], want["verdict"])
    np.testing.assert_allclose(d["continuous/settle_time"], want["settle_time"], rtol=1e-12)
    verdict, counts = aggregate(want["verdict"])
    text = (tmp_path / "c" / "CERTIFICATE.md").read_text()
    assert f"**Verdict (continuous time): {verdict.upper()}" in text.replace("HOLDS on these starts", "HOLDS")
    assert ", ".join(f"{k} {v}" for k, v in counts.items()) in text
    assert "### Sampled" in text and "not run (radius_directions = 0)" in text
    files = _part_figures(cert, tmp_path / "c", formats="svg")
    assert [f.name for f in files] == ["certify_continuous.svg"]
    assert files[0].read_bytes()[:5] == b"<?xml"


def test_default_continuous_samples_fit_small_sample_counts():
    assert CertifySettings().continuous_samples == 12
    assert CertifySettings(samples=5, closed_loop_samples=5).continuous_samples == 5
    assert CertifySettings(samples=5, closed_loop_samples=5, continuous_samples=0).continuous_samples == 0


def test_median_radius_is_the_usual_median_with_brackets_kept():
    """8 directions: the mean of the 4th and 5th radius (not the lower one); a middle value that
    is only a bracket (below the range = 0, above = inf) keeps the lower median's meaning."""
    import numpy as np

    from fixedtime.studies.certify.verdicts import lower_median, median_radius

    v = np.array([5.05, 1.6, 2.2, 3.48, 2.64, 4.0, 1.9, 3.04])
    assert median_radius(v) == pytest.approx((2.64 + 3.04) / 2)          # by hand: sorted ..., 2.64, 3.04, ...
    assert lower_median(v) == 2.64
    assert median_radius(np.array([1.0, 2.0, 3.0])) == 2.0
    assert median_radius(np.array([0.0, 0.0, 0.0, 0.0, 2.0, 3.0, 4.0, 5.0])) == 0.0   # "below" in the middle
    assert median_radius(np.array([1.0, 2.0, np.inf, np.inf])) == 2.0              # one middle value "above"
    assert np.isnan(median_radius(np.array([])))
