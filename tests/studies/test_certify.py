"""fixedtime.studies.certify: per-run times against full single runs, reduced dynamics
against quadrature, resume against an uninterrupted run."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy.integrate import quad

from fixedtime import paper, simulate
from fixedtime.studies.certify import CertifySettings, certify, reduced_times, sample_initial_errors
from fixedtime.cli import main
from fixedtime.controllers import FTNSMGains
from fixedtime.controllers.factory import make_controller

TOLS = (0.1, 0.01, 0.001)
R = 11 / 13
HI = 9 / 7


def _settle_time(t, err, tol):
    """First time after which err stays <= tol until the last sample (inf: never)."""
    bad = np.nonzero(err > tol)[0]
    if bad.size == 0:
        return t[0]
    if bad[-1] == t.size - 1:
        return math.inf
    return t[bad[-1] + 1]


def _small(**kw):
    base = dict(samples=10, closed_loop_samples=10, seed=3, t_final=2.0, chunk_size=4, reduced_chunk_size=4,
                configs=("ftnsm", "ni", "ctc"), sigma_band=0.5, dt_check_runs=0, continuous_samples=0,
                radius_directions=0)
    base.update(kw)
    return CertifySettings(**base)


def test_closed_loop_times_equal_single_run_recomputation():
    s = _small()
    cert = certify(settings=s)
    setup = paper.paper_case(1)
    qd, dqd, _ = setup.reference(0.0)
    e0, de0 = sample_initial_errors(s.samples, s.seed, s.low, s.high)
    assert np.array_equal(cert.data["e0"], e0)
    statuses = set()
    for c, (name, sets) in {"ftnsm": ("ftnsm", {}), "ni": ("ftnsm", {"surface": "ni"}),
                            "ctc": ("ctc", {})}.items():
        ctrl = make_controller(name, setup.model, sets)
        for b in range(s.closed_loop_samples):
            r = simulate(setup.plant, ctrl, setup.reference, q0=qd + e0[b], dq0=dqd + de0[b], t_final=s.t_final,
                         dt=s.dt, disturbance=setup.disturbance, bound=s.bound)
            code = {"ok": 0, "diverged": 1, "non-finite": 2}[r.status]
            statuses.add(r.status)
            assert cert.data[f"{c}/status"][b] == code
            err = np.abs(r.q - r.q_ref).max(axis=1)
            for k, tol in enumerate(TOLS):
                want = _settle_time(r.t, err, tol) if r.ok else math.inf
                got = cert.data[f"{c}/conv"][b, k]
                assert got == pytest.approx(want, abs=1e-12) if math.isfinite(want) else math.isinf(got), \
                    (c, b, tol, got, want)
            if c == "ctc":
                assert np.isnan(cert.data[f"{c}/sigma_time"][b])
            else:
                want = _settle_time(r.t, r.sigma_norm, s.sigma_band) if r.ok else math.inf
                got = cert.data[f"{c}/sigma_time"][b]
                assert got == pytest.approx(want, abs=1e-12) if math.isfinite(want) else math.isinf(got)
    # the sample exercises both outcomes, so the comparison covers failed runs too
    assert statuses >= {"ok", "diverged"}
    # the summary's maximum is the maximum of the per-run data
    r0 = cert.summary["closed"]["ctc"]["tolerances"][0]
    fin = np.isfinite(cert.data["ctc/conv"][:, 0])
    assert r0["max"] == cert.data["ctc/conv"][fin, 0].max()


def _quad_time(z0, tol, a1, a2, surface, chi=False):
    """t = integral_tol^|z0| dz / f(z) for the scalar reduced dynamics dz/dt = -f(z)."""
    z0 = abs(z0)
    if z0 <= tol:
        return 0.0

    def inv_f(z):
        th = HI if surface == "huang_jia" else (1.0 if z < 1.0 else HI)
        c = 1.0 + 2.0 * 5.0 * math.atan(2.0 * z ** 3) / math.pi if chi else 1.0
        return 1.0 / (c * (a1 * z ** th + a2 * z ** R))

    pts = [1.0] if tol < 1.0 < z0 else None
    return quad(inv_f, tol, z0, points=pts, limit=200, epsabs=1e-12, epsrel=1e-11)[0]


@pytest.mark.parametrize("surface", ["huang_jia", "ni"])
def test_reduced_times_equal_quadrature_decoupled(surface):
    # chi = 1 and Theta per element (or fixed): the joints decouple; each is a scalar ODE
    rng = np.random.default_rng(7)
    z0 = 10.0 ** rng.uniform(-3, 2, size=(15, 2)) * np.where(rng.random((15, 2)) < 0.5, -1.0, 1.0)
    T, T0 = reduced_times(z0, tolerances=TOLS, surface=surface)
    a1, a2 = (1.6, 1.7), (0.7, 1.3)
    for b in range(z0.shape[0]):
        for k, tol in enumerate(TOLS):
            want = max(_quad_time(z0[b, i], tol, a1[i], a2[i], surface) for i in range(2))
            assert T[b, k] == pytest.approx(want, abs=1e-6, rel=1e-7)
        # time to exactly 0 in the variable P = |z|^(1-r): dt = dP / ((1-r)(a1 P^xi + a2)), no singularity
        want0 = 0.0
        for i in range(2):
            P0 = abs(z0[b, i]) ** (1 - R)

            def g(P, i=i):
                z = P ** (1 / (1 - R))
                th = HI if surface == "huang_jia" else (1.0 if z < 1.0 else HI)
                return 1.0 / ((1 - R) * (a1[i] * z ** (th - R) + a2[i]))

            want0 = max(want0, quad(g, 0.0, P0, points=[1.0] if P0 > 1 else None, epsabs=1e-12, epsrel=1e-11)[0])
        assert T0[b] == pytest.approx(want0, abs=1e-6, rel=1e-7)


def test_reduced_times_equal_quadrature_one_joint_ftnsm():
    # one joint: chi(|z|) and Theta(|z|) make it a scalar ODE again
    z0 = np.array([[3e-3], [-0.05], [0.9], [1.0], [-7.0], [80.0]])
    g = FTNSMGains(a1=1.6, a2=0.7)
    T, _ = reduced_times(z0, gains=g, tolerances=TOLS, surface="ftnsm")
    for b in range(z0.shape[0]):
        for k, tol in enumerate(TOLS):
            assert T[b, k] == pytest.approx(_quad_time(z0[b, 0], tol, 1.6, 0.7, "ni", chi=True), abs=1e-6, rel=1e-7)


def test_certificate_reduced_data_and_bounds():
    s = _small(samples=12, closed_loop_samples=0, configs=())
    cert = certify(settings=s)
    e0 = cert.data["e0"]
    for surf in ("huang_jia", "ni"):
        T = cert.data[f"reduced_{surf}/time"]
        for b in range(0, 12, 4):
            want = max(_quad_time(e0[b, i], 0.01, (1.6, 1.7)[i], (0.7, 1.3)[i], surf) for i in range(2))
            assert T[b, 1] == pytest.approx(want, abs=1e-6, rel=1e-7)
    # the Theorem 1 bound typed in from (15): 13/(1.6*2) ln(1+1.6/0.7) + 7/(1.6*2)
    assert cert.bounds["Theorem 1 (15)"] == pytest.approx(13 / 3.2 * math.log(1 + 1.6 / 0.7) + 7 / 3.2)
    for surf, r in cert.summary["reduced"].items():
        assert r["exceed_zero"] == int((cert.data[f"reduced_{surf}/time_zero"] > r["bound"]).sum())


def _interrupt_after(k):
    seen = []

    def progress(done, total, label, seconds):
        seen.append(label)
        if len(seen) >= k:
            raise KeyboardInterrupt("simulated interruption")
    return progress, seen


def test_resume_after_interruption_equals_uninterrupted(tmp_path):
    s = _small(samples=8, closed_loop_samples=8, configs=("ftnsm", "ctc"), dt_check_runs=2)
    full = certify(tmp_path / "full", settings=s, figures=False)
    progress, seen = _interrupt_after(3)
    with pytest.raises(KeyboardInterrupt):
        certify(tmp_path / "part", settings=s, figures=False, progress=progress)
    chunks = sorted(p.name for p in (tmp_path / "part" / "chunks").glob("*.npz"))
    assert len(chunks) == 3 and not (tmp_path / "part" / "CERTIFICATE.md").exists()
    resumed = certify(tmp_path / "part", settings=s, figures=False, resume=True)
    assert resumed.reused_chunks == 3
    assert resumed.computed_chunks == full.computed_chunks - 3
    assert set(resumed.data) == set(full.data)
    for k, v in full.data.items():
        np.testing.assert_array_equal(resumed.data[k], v, err_msg=k)
    assert (tmp_path / "part" / "CERTIFICATE.md").read_text() == (tmp_path / "full" / "CERTIFICATE.md").read_text()
    # other settings: nothing is reused
    again = certify(tmp_path / "part", settings=_small(samples=8, closed_loop_samples=8, seed=4,
                                                       configs=("ftnsm", "ctc"), dt_check_runs=0),
                    figures=False, resume=True)
    assert again.reused_chunks == 0


def test_any_executor_gives_the_same_result():
    s = _small(samples=6, closed_loop_samples=6, configs=("ni",), chunk_size=2, reduced_chunk_size=3)
    here = certify(settings=s)
    with ThreadPoolExecutor(max_workers=2) as ex:
        there = certify(settings=s, executor=ex, threads=1)
    for k, v in here.data.items():
        np.testing.assert_array_equal(there.data[k], v, err_msg=k)


def test_sampler_is_log_uniform_and_seeded():
    e0, de0 = sample_initial_errors(4000, seed=5)
    e0b, _ = sample_initial_errors(4000, seed=5)
    assert np.array_equal(e0, e0b)
    for x in (e0, de0):
        m = np.log10(np.linalg.norm(x, axis=1))
        assert m.min() >= -3 - 1e-12 and m.max() <= 2 + 1e-12
        # about a fifth of the samples per decade
        counts = np.histogram(m, bins=np.arange(-3, 3))[0]
        assert (np.abs(counts / 4000 - 0.2) < 0.03).all()


@pytest.mark.parametrize("kw, word", [({"samples": 0}, "samples"), ({"configs": ("pid",)}, "configs"),
                                      ({"closed_loop_samples": 20, "samples": 10}, "closed_loop_samples"),
                                      ({"low": 1.0, "high": 0.1}, "low"), ({"tolerances": (0.1, -1)}, "tolerances"),
                                      ({"theta_switch": "both"}, "theta_switch")])
def test_bad_settings_name_the_argument(kw, word):
    with pytest.raises(ValueError, match=word):
        CertifySettings(**kw)


def test_cli_writes_certificate(tmp_path):
    out = tmp_path / "c"
    rc = main(["certify", "--out", str(out), "--samples", "20", "--closed-loop-samples", "4", "--t-final", "1",
               "--configs", "ftnsm,ctc", "--executor", "none", "--no-figures", "--sigma-band", "0.5",
               "--continuous-samples", "0", "--radius-directions", "0"])
    assert rc == 0
    text = (out / "CERTIFICATE.md").read_text()
    assert "Verdicts" in text and "Theorem 1 (15)" in text
    assert (out / "certificate.npz").exists()
    assert main(["certify", "--out", str(out), "--samples", "0", "--executor", "none"]) == 2


@pytest.mark.parametrize("growth, code, borderline", [(1.09, "bounded", True), (1.16, "grows", True),
                                                      (1.40, "grows", False), (1.00, "bounded", False)])
def test_certify_verdict_has_a_borderline_band(growth, code, borderline):
    """The growth test of the closed-loop verdict (largest settling time of the top decade over the
    one below, against 1.15) reports its margin and is borderline within 10 % of 1.15, as the
    reproduction's claims are; the rule's own answer stays in ``code``."""
    import numpy as np

    from fixedtime.studies.certify.verdicts import GROWTH_LIMIT, _verdict

    mag = np.logspace(-3, 2, 1000, endpoint=False)        # 200 runs in each of five decades
    times = np.where(mag >= 10.0, growth, 1.0)
    v = _verdict(mag, times, 30.0, 7.02, "Theorem 1 (15)", 1e-3, 1e2)
    assert v["top_decade_ratio"] == pytest.approx(growth)
    assert v["margins"]["growth"] == pytest.approx((growth - GROWTH_LIMIT) / GROWTH_LIMIT)
    assert v["margins"]["bound"] == pytest.approx((growth - 7.02) / 7.02)
    assert v["code"] == code and v["borderline"] is borderline
    assert v["text"].startswith("BORDERLINE") is borderline
