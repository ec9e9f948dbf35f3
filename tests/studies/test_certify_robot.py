"""``certify --robot``: a robot certificate's per-run arrays against independent
simulate() runs of the same starts (closed loop, peak-torque grid, per-joint
torque limits), the robot in the fingerprint (resume does not reuse another
robot's chunks), and a Panda smoke run of the CLI."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="needs the robots extra: pip install 'fixedtime[robots]'")

from fixedtime import simulate  # noqa: E402
from fixedtime.cli import main  # noqa: E402
from fixedtime.controllers.factory import make_controller  # noqa: E402
from fixedtime.robots import robot_case, robust_gain_scale, scaled_gain_settings  # noqa: E402
from fixedtime.studies.certify import CertifySettings, certify, sample_initial_errors  # noqa: E402
from fixedtime.studies.certify.case import case_of  # noqa: E402
from fixedtime.studies.certify.sampled import WINDOW_FRACTION, ray_directions  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "plants"))  # the URDF fixtures of tests/plants
from urdf_fixtures import THREE_LINK_URDF, TWO_LINK_URDF  # noqa: E402

TOLS = (0.1, 0.01)
CONFIGS = {"ftnsm": ("ftnsm", {}), "ni": ("ftnsm", {"surface": "ni"}), "anftsmc": ("anftsmc", {}),
           "ctc": ("ctc", {})}


@pytest.fixture(scope="module")
def three_link(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "three_link.urdf"
    path.write_text(THREE_LINK_URDF)
    return str(path)


@pytest.fixture(scope="module")
def two_link(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "two_link.urdf"
    path.write_text(TWO_LINK_URDF.format(l1=1.0, l2=0.8, m1=2.0, m2=1.5))
    return str(path)


def _settings(robot, **kw):
    base = dict(robot=robot, samples=6, closed_loop_samples=4, seed=2, t_final=1.0, chunk_size=2,
                reduced_chunk_size=3, tolerances=TOLS, configs=tuple(CONFIGS), sigma_band=0.5, dt_check_runs=0,
                radius_directions=0)
    base.update(kw)
    return CertifySettings(**base)


from test_certify import _settle_time  # noqa: E402  (the paper-arm tests' independent settling rule)


def _independent(robot, config, scale=True):
    """The case and the controller of ``config`` built here from the public pieces."""
    case = robot_case(robot)
    name, sets = CONFIGS[config]
    base = scaled_gain_settings(name, robust_gain_scale(case.plant, case.model, case.disturbance)) if scale else {}
    return case, make_controller(name, case.model, {**base, **sets})


def test_robot_closed_loop_equals_independent_simulate(three_link):
    s = _settings(three_link)
    assert s.n_joints == 3 and s.torque_limit == (40.0, 30.0, 20.0) and s.continuous_samples == 0
    cert = certify(settings=s)
    d = cert.data
    e0, de0 = sample_initial_errors(s.samples, s.seed, s.low, s.high, n=3)
    np.testing.assert_array_equal(d["e0"], e0)
    np.testing.assert_array_equal(d["de0"], de0)
    statuses = set()
    for c in CONFIGS:
        case, ctrl = _independent(three_link, c)
        qd, dqd, _ = case.reference(0.0)
        over = 0
        for b in range(s.closed_loop_samples):
            r = simulate(case.plant, ctrl, case.reference, q0=qd + e0[b], dq0=dqd + de0[b], t_final=s.t_final,
                         dt=s.dt, disturbance=case.disturbance, bound=s.bound)
            statuses.add(r.status)
            assert d[f"{c}/status"][b] == {"ok": 0, "diverged": 1, "non-finite": 2}[r.status], (c, b)
            peak = np.abs(r.tau).max(axis=0)
            np.testing.assert_allclose(d[f"{c}/peak_tau_joint"][b], peak, rtol=1e-12, atol=0, err_msg=f"{c} {b}")
            assert d[f"{c}/peak_tau"][b] == pytest.approx(peak.max(), rel=1e-12)
            err = np.abs(r.q - r.q_ref).max(axis=1)
            for k, tol in enumerate(TOLS):
                want = _settle_time(r.t, err, tol) if r.ok else math.inf
                got = d[f"{c}/conv"][b, k]
                assert got == pytest.approx(want, abs=1e-12) if math.isfinite(want) else math.isinf(got), (c, b, tol)
            over += int(r.ok and (peak > np.array([40.0, 30.0, 20.0])).any())
        lim = cert.summary["closed"][c]["limit"]
        assert lim["over"] == over and lim["limits"] == [40.0, 30.0, 20.0]
    assert "ok" in statuses
    # the bounds use n = 3 and the kappa-scaled gains
    from fixedtime import bounds

    g = _independent(three_link, "ftnsm")[1].gains
    assert cert.bounds["Theorem 1 (15)"] == pytest.approx(float(bounds.theorem1_bound(g, 3)[1]), rel=1e-12)
    est = bounds.settling_time_estimate(g, 3)
    assert cert.bounds["T_bar+T_sigma (reconstructed, min over l)"] == pytest.approx(est["T_min"], rel=1e-12)


def test_robot_sampled_and_physical_parts_equal_independent_runs(three_link, tmp_path):
    """The peak-torque grid and its per-joint limit usage equal independent zoh runs;
    CERTIFICATE.md says what ran."""
    s = _settings(three_link, samples=3, closed_loop_samples=2, configs=("ftnsm",), radius_directions=2,
                  radius_steps=(1e-3,), radius_iters=1, radius_grid=4, radius_t_final=1.0, radius_low=0.01,
                  radius_high=5.0)
    cert = certify(tmp_path / "c", settings=s)
    d = cert.data
    case, ctrl = _independent(three_link, "ftnsm")
    qd, dqd, _ = case.reference(0.0)
    dirs = ray_directions(2, seed=s.seed, n=3)
    np.testing.assert_array_equal(d["radius/directions"], dirs)
    L = np.array([40.0, 30.0, 20.0])
    for j in range(2):
        for g, rad in enumerate(d["radius/grid"]):
            x = rad * dirs[j]
            r = simulate(case.plant, ctrl, case.reference, q0=qd + x[:3], dq0=dqd + x[3:], t_final=1.0, dt=1e-3,
                         hold="zoh", control_period=1e-3, disturbance=case.disturbance, bound=s.bound)
            peak = np.abs(r.tau).max(axis=0)
            assert d["grid_0/peak_torque"][j, g] == pytest.approx(peak.max(), rel=1e-12)
            assert d["grid_0/limit_usage"][j, g] == pytest.approx((peak / L).max(), rel=1e-12)
            late = r.t >= (1.0 - WINDOW_FRACTION) * 1.0 - 1e-12
            conv = r.ok and np.abs(r.q - r.q_ref)[late].max() <= s.converge_tol
            assert bool(d["grid_0/converged"][j, g]) == bool(conv)
    # the summary's over-limit radius from the per-joint usage, not from one number
    conv, use = d["grid_0/converged"], d["grid_0/limit_usage"]
    assert conv.any() and not conv.all()
    over = np.nonzero((conv & (use > 1.0)).any(axis=0))[0]
    want = float(d["radius/grid"][over[0]]) if over.size else math.inf
    assert cert.summary["physical"]["rows"][0]["over_limit_radius"] == want
    text = (tmp_path / "c" / "CERTIFICATE.md").read_text()
    assert "Robot: **" in text and "yaw, shoulder, elbow" in text and "[40, 30, 20] N m" in text
    assert "robust terms scaled by kappa" in text
    assert "Not run: the continuous-time part" in text and "R^3" in text
    for f in ("certify_physical.png", "certify_sampled.png", "certify_closed_loop.png"):
        assert (tmp_path / "c" / f).stat().st_size > 0


def test_resume_does_not_reuse_another_robots_chunks(three_link, two_link, tmp_path):
    s = _settings(three_link, samples=3, closed_loop_samples=2, configs=("ctc",))
    first = certify(tmp_path / "c", settings=s, figures=False)
    assert certify(tmp_path / "c", settings=s, figures=False, resume=True).computed_chunks == 0
    other = _settings(two_link, samples=3, closed_loop_samples=2, configs=("ctc",))
    assert other.fingerprint() != s.fingerprint()
    again = certify(tmp_path / "c", settings=other, figures=False, resume=True)
    assert again.reused_chunks == 0 and again.data["e0"].shape == (3, 2)
    assert first.data["e0"].shape == (3, 3)
    # the same robot with the paper's gains is another certificate, and it runs the paper's gains
    paper_gains = _settings(three_link, samples=3, closed_loop_samples=1, configs=("ftnsm",), scale_gains=False)
    assert paper_gains.fingerprint() != _settings(three_link, samples=3, closed_loop_samples=1,
                                                  configs=("ftnsm",)).fingerprint()
    pg = certify(tmp_path / "pg", settings=paper_gains)
    case, ctrl = _independent(three_link, "ftnsm", scale=False)
    qd, dqd, _ = case.reference(0.0)
    r = simulate(case.plant, ctrl, case.reference, q0=qd + pg.data["e0"][0], dq0=dqd + pg.data["de0"][0],
                 t_final=1.0, disturbance=case.disturbance)
    np.testing.assert_allclose(pg.data["ftnsm/peak_tau_joint"][0], np.abs(r.tau).max(axis=0), rtol=1e-12)
    assert "the paper's Section 4 gains unchanged" in (tmp_path / "pg" / "CERTIFICATE.md").read_text()
    # an edited URDF at the same path is another robot too
    edited = tmp_path / "edited.urdf"
    edited.write_text(THREE_LINK_URDF)
    fp = _settings(str(edited)).fingerprint()
    mass = case_of(str(edited)).setup.plant.total_mass()
    edited.write_text(THREE_LINK_URDF.replace('<mass value="0.8"/>', '<mass value="0.85"/>'))
    assert _settings(str(edited)).fingerprint() != fp
    assert case_of(str(edited)).setup.plant.total_mass() == pytest.approx(mass + 0.05, rel=1e-12)  # read again
    # and the paper's arm keeps its own fingerprint (robot fields left out of it)
    assert "robot" not in CertifySettings(samples=3, closed_loop_samples=2).as_dict()


@pytest.mark.parametrize("kw, word", [
    ({"continuous_samples": 3}, "continuous_samples"),
    ({"torque_limit": (1.0, 2.0)}, "one value per joint"),
    ({"torque_limit": (1.0, -2.0, 3.0)}, "torque_limit"),
    ({"robot": ""}, "robot"),
])
def test_bad_robot_settings(three_link, kw, word):
    base = dict(robot=three_link, samples=3, closed_loop_samples=2)
    base.update(kw)
    with pytest.raises(ValueError, match=word):
        CertifySettings(**base)
    with pytest.raises(ValueError, match="scale_gains"):
        CertifySettings(samples=3, closed_loop_samples=2, scale_gains=False)


def test_panda_cli_smoke(tmp_path):
    out = tmp_path / "p"
    rc = main(["certify", "--robot", "panda", "--out", str(out), "--samples", "2", "--closed-loop-samples", "2",
               "--t-final", "0.3", "--configs", "ftnsm,ctc", "--executor", "none", "--sigma-band", "0.5",
               "--radius-directions", "1", "--radius-steps", "1e-3", "--radius-iters", "1", "--radius-grid", "2",
               "--radius-t-final", "0.3"])
    assert rc == 0
    text = (out / "CERTIFICATE.md").read_text()
    assert "**panda**, 7 joints" in text and "panda_joint7" in text
    assert "[87, 87, 87, 87, 12, 12, 12] N m (the URDF effort limits)" in text
    assert "scaled by kappa = " in text and "n = 7" in text
    with np.load(out / "certificate.npz") as f:
        assert f["e0"].shape == (2, 7) and f["ftnsm__peak_tau_joint"].shape == (2, 7)
        assert '"robot": "panda"' in str(f["settings"])


def test_paper_arm_as_urdf_gives_the_paper_certificate(tmp_path, monkeypatch):
    """Second implementation: the paper's arm written as a URDF (compiled tree dynamics),
    run through the robot path of certify with the paper's own case (model = 5/6 of the
    true arm, reference (27), disturbance (26), the paper's gains), gives the closed-loop
    arrays of the paper-arm certificate on the same samples."""
    from fixedtime import PaperReference, TwoLinkParams, paper
    from fixedtime.disturbances import PaperDisturbance
    from fixedtime.plants import PinocchioRobot
    from fixedtime.studies.certify import case as case_mod

    p = TwoLinkParams()
    path = tmp_path / "paper_arm.urdf"
    path.write_text(TWO_LINK_URDF.format(m1=p.m1, m2=p.m2, l1=p.l1, l2=p.l2))
    robot = PinocchioRobot(path, gravity=(0.0, -p.g, 0.0), armature=(p.J1, p.J2))
    ref = paper.paper_case(1)
    setup = paper.PaperSetup(plant=robot, model=robot.nominal(5.0 / 6.0), reference=PaperReference(),
                             disturbance=PaperDisturbance(), q0=ref.q0, dq0=ref.dq0)
    urdf_case = case_mod.Case(setup=setup, robot="paper_arm_urdf", joint_names=("q1", "q2"),
                              effort_limits=(100.0, 100.0))
    real = case_mod.case_of
    monkeypatch.setattr(case_mod, "case_of", lambda robot=None, scale_gains=True, inertia="check":
                        urdf_case if robot == "paper_arm_urdf" else real(robot, scale_gains, inertia))
    kw = dict(samples=6, closed_loop_samples=6, seed=5, t_final=2.0, chunk_size=3, reduced_chunk_size=6,
              configs=("ftnsm", "huang_jia", "ctc", "anftsmc"), sigma_band=0.5, dt_check_runs=0,
              continuous_samples=0, radius_directions=0, torque_limit=None)
    a = certify(settings=CertifySettings(**kw)).data
    b = certify(settings=CertifySettings(robot="paper_arm_urdf", **kw)).data
    np.testing.assert_array_equal(a["e0"], b["e0"])
    statuses = set()
    for c in kw["configs"]:
        np.testing.assert_array_equal(a[f"{c}/status"], b[f"{c}/status"], err_msg=c)
        statuses.update(a[f"{c}/status"].tolist())
        ok = a[f"{c}/status"] == 0
        # the tree and the closed form agree to ~1e-12 per evaluation; a stiff run from a large
        # error (peak torque ~ 800 N m) amplifies that round-off to a few 1e-6 relative
        np.testing.assert_allclose(b[f"{c}/peak_tau"][ok], a[f"{c}/peak_tau"][ok], rtol=1e-5, err_msg=c)
        np.testing.assert_allclose(b[f"{c}/max_error"][ok], a[f"{c}/max_error"][ok], rtol=1e-5, atol=1e-10,
                                   err_msg=c)
        small = ok & (a[f"{c}/peak_tau"] < 100.0)
        assert small.any(), c
        np.testing.assert_allclose(b[f"{c}/peak_tau"][small], a[f"{c}/peak_tau"][small], rtol=1e-9, err_msg=c)
        # settling times are step times: equal unless a crossing sits within round-off of a tolerance
        np.testing.assert_allclose(b[f"{c}/conv"], a[f"{c}/conv"], rtol=0, atol=1.5e-3, err_msg=c)
        np.testing.assert_allclose(b[f"{c}/peak_tau_joint"].max(axis=1), b[f"{c}/peak_tau"], rtol=0, atol=0)
    assert 0 in statuses
