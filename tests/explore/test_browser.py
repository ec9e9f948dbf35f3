"""The explorer page in a real headless Chromium (Selenium), against the native engine.

Needs Debian's ``chromium`` and ``chromium-driver`` (and selenium, in the test extra);
skipped where they are missing, an error in CI. The page is written by
``write_static`` and served by the explorer's own server on 127.0.0.1; every run
happens in the page's worker (engine.wasm). Each test drives the page's inputs as a
person does (events on the elements) and checks what the page plots, its metrics,
bound and command against ``fixedtime.simulate`` and ``fixedtime.metrics`` run here for
the same settings: the WebAssembly engine against the native one.

Set FIXEDTIME_EXPLORE_LATENCY=FILE to write the latency figures (JSON) and
FIXEDTIME_EXPLORE_SCREENSHOT=DIR to write screenshots at 1,280 and 800 px.
"""

import json
import os
import shutil
import statistics
import threading
import time
from pathlib import Path

import numpy as np
import pytest

webdriver = pytest.importorskip("selenium.webdriver")

from fixedtime import metrics as ftm
from fixedtime.bounds import theorem1_bound
from fixedtime.controllers import registry
from fixedtime.explore.config import ExploreConfig, RobotSpec, gains_toml, run_config, to_command
from fixedtime.explore.page_data import METRIC_ROWS

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
if os.environ.get("CI") and not (CHROMIUM and DRIVER):  # CI installs them: never pass by skipping there
    raise RuntimeError("the browser tests need Debian's chromium and chromium-driver (apt-get install)")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER),
                                reason="needs Debian's chromium and chromium-driver (apt-get install)")

#: the agreement of the page's runs with fixedtime.simulate (docs/explore.md: the libm of the
#: module is wasi-libc's, the native engine's the system's; measured: below 1e-15 rad here)
E_TOL = 1e-12


def _serve(folder):
    from fixedtime.explore.server import make_server

    srv = make_server(folder, 0, "127.0.0.1")
    threading.Thread(target=srv.serve_forever, kwargs={"poll_interval": 0.1}, daemon=True).start()
    return srv, f"http://127.0.0.1:{srv.server_address[1]}/"


@pytest.fixture(scope="module")
def paper_url(tmp_path_factory):
    from fixedtime.explore import write_static

    folder = write_static(tmp_path_factory.mktemp("page"))
    srv, url = _serve(folder)
    yield url
    srv.shutdown()
    srv.server_close()


@pytest.fixture(scope="module")
def drv():
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1280,900",
              "--force-device-scale-factor=1", "--disable-gpu"):
        opts.add_argument(a)
    d = webdriver.Chrome(service=Service(executable_path=DRIVER), options=opts)
    d.set_script_timeout(120)
    yield d
    d.quit()


def _open(drv, url):
    drv.get(url)
    _wait(drv, lambda: drv.execute_script("return window.__ft && window.__ft.done"))


def _wait(drv, cond, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        v = cond()
        if v:
            return v
        errors = drv.execute_script("return window.__ft ? window.__ft.errors : []")
        assert not errors, f"the page reported errors: {errors}"
        time.sleep(0.02)
    raise AssertionError("the page did not finish a run in time")


def _js(drv, script, *args):
    return drv.execute_script(script, *args)


def _done(drv):
    return _js(drv, "return window.__ft.done || 0")


def _act(drv, script, *args, wait=True):
    """Run ``script`` (an input event) and, with ``wait``, wait until the page has drawn and
    measured the run it started; returns the run's number. The input and the wait are one
    script call that listens for the page's "ft:done" event: no round trips of the test
    (Python, chromedriver, the page's main thread) run beside the page's run, which the
    latency test measures."""
    got = drv.execute_async_script("""const done = arguments[arguments.length - 1];
        const ft = window.__ft, before = ft.requested;
        (function () { %s }).apply(null, Array.from(arguments).slice(0, -1));
        const run = ft.requested;
        if (!arguments[arguments.length - 2] || run <= before || ft.errors.length || (ft.done || 0) >= run)
          return done([before, run, ft.errors]);
        const late = () => ft.errors.concat(["the page did not finish run " + run + " in time"]);
        const timer = setTimeout(() => { stop(); done([before, run, late()]); }, 110e3);
        const fail = setInterval(() => { if (ft.errors.length) { stop(); done([before, run, ft.errors]); } }, 250);
        function stop() { removeEventListener("ft:done", on); clearTimeout(timer); clearInterval(fail); }
        function on() { if ((ft.done || 0) >= run) { stop(); done([before, run, ft.errors]); } }
        addEventListener("ft:done", on);""" % script, *args, bool(wait))
    before, after, errors = got
    assert not errors, f"the page reported errors: {errors}"
    assert after > before, "the input started no run"
    return after


def _type(drv, id_, text, wait=True):
    return _act(drv, """const e = document.getElementById(arguments[0]); e.value = arguments[1];
                        e.dispatchEvent(new Event('input', {bubbles: true}));""", id_, text, wait=wait)


def _select(drv, id_, value, wait=True):
    return _act(drv, """const e = document.getElementById(arguments[0]); e.value = arguments[1];
                        e.dispatchEvent(new Event('change', {bubbles: true}));""", id_, value, wait=wait)


def _slide(drv, id_, value, release=True):
    """Drag a slider to ``value`` (input events); with ``release``, let go (change event)."""
    script = """const e = document.getElementById(arguments[0]); e.value = arguments[1];
                e.dispatchEvent(new Event('input', {bubbles: true}));"""
    if release:
        script += "e.dispatchEvent(new Event('change', {bubbles: true}));"
    return _act(drv, script, id_, str(value))


def _plotted(drv):
    return json.loads(_js(drv, """const p = window.__ft.lastPlot; const f = (o) => o && Object.fromEntries(
        Object.entries(o).map(([k, v]) => [k, Array.from(v, (x) => Number.isNaN(x) ? null : x)]));
        return JSON.stringify({t: p.t, main: f(p.main), compare: f(p.compare), N: p.N, kind: p.kind});"""))


def _check_against(drv, plotted, which, cfg, n, atol=E_TOL):
    """The plotted samples of ``which`` (main / compare) against fixedtime.simulate of ``cfg``."""
    res, ctrl = run_config(cfg)
    t = np.array(plotted["t"])
    k = np.rint(t / 1e-3).astype(int)
    assert np.array_equal(k * 1e-3, t)  # the plotted times are the samples' own
    lines = plotted[which]
    kept = k < res.t.size
    for i in range(n):
        e = np.array(lines[f"e{i}"], dtype=float)
        tau = np.array(lines[f"tau{i}"], dtype=float)
        assert np.isnan(e[~kept]).all()
        np.testing.assert_allclose(e[kept], res.error[k[kept], i], rtol=0, atol=atol, err_msg=f"{which} e joint {i + 1}")
        if atol == E_TOL:
            np.testing.assert_allclose(tau[kept], res.tau[k[kept], i], rtol=1e-9, atol=1e-9, err_msg=f"{which} tau {i + 1}")
    if which == "main" and atol == E_TOL:
        for j in range(ctrl.n_state):
            x = np.array(lines[f"x{j}"], dtype=float)
            np.testing.assert_allclose(x[kept], res.controller_state[k[kept], j], rtol=1e-9, atol=1e-12)
    return res


def _metric_reference(res):
    """The page's metric rows from fixedtime.metrics.summarize, the library's table of one run
    (windowed metrics NaN where the window holds no sample of the run)."""
    summ = ftm.summarize(res)
    out = []
    for _, key, _ in METRIC_ROWS:
        out.append(summ["convergence_time"][repr(float(key))] if isinstance(key, float) else summ[key])
    return np.array(out, dtype=float)


def _check_metrics(drv, res):
    raw = json.loads(_js(drv, """return JSON.stringify(window.__ft.metrics.main,
        (k, v) => (v === Infinity ? 'inf' : v === -Infinity ? '-inf' : v))"""))
    page = np.array([[float("nan") if v is None else float(v) for v in row] for row in raw])
    ref = _metric_reference(res)
    np.testing.assert_allclose(page, ref, rtol=1e-7, atol=1e-12)


def _cfg_now(**kw):
    return ExploreConfig(**kw)


# ---- the paper's arm -------------------------------------------------------------------------------
def test_first_page_plots_what_simulate_gives(drv, paper_url):
    _open(drv, paper_url)
    cfg = _cfg_now()
    res = _check_against(drv, _plotted(drv), "main", cfg, 2)
    _check_metrics(drv, res)
    assert _js(drv, "return document.getElementById('command').value") == to_command(cfg)[0]
    total = float(_js(drv, "return document.getElementById('bound').dataset.total"))
    assert total == pytest.approx(theorem1_bound(run_config(cfg)[1].gains, 2)[1], rel=1e-14)
    prov = _js(drv, "return document.getElementById('provenance').textContent")
    from fixedtime import __version__

    assert f"fixedtime {__version__}, commit " in prov
    # the download is the gains file simulate --gains reads, for this configuration
    _js(drv, "document.getElementById('download_gains').click()")
    assert _js(drv, "return window.__ft.downloaded") == gains_toml(cfg)
    # nothing but the page's files is served
    assert drv.execute_script("return fetch('../../etc/passwd').then(r => r.status)") == 404


def test_every_input_kind_reruns_as_simulate(drv, paper_url):
    _open(drv, paper_url)
    # a number field
    _type(drv, "gain_alpha3", "1.2")
    cfg = _cfg_now(gains={"alpha3": 1.2})
    _check_against(drv, _plotted(drv), "main", cfg, 2)
    # a select (an errata option)
    _select(drv, "option_uv", "corless")
    cfg = cfg.with_(options={"uv": "corless"})
    res = _check_against(drv, _plotted(drv), "main", cfg, 2)
    _check_metrics(drv, res)
    assert _js(drv, "return document.getElementById('command').value") == to_command(cfg)[0]
    # a slider: dragging previews a shorter horizon, the release runs the full one
    _slide(drv, "gain_Theta1", 11, release=False)
    p = _plotted(drv)
    assert p["kind"] == "preview" and p["N"] < 30000
    _check_against(drv, p, "main", cfg.with_(gains={**cfg.gains, "Theta1": 11}, t_final=p["N"] * 1e-3), 2)
    _slide(drv, "gain_Theta1", 11)
    p = _plotted(drv)
    assert p["kind"] == "full" and p["N"] == 30000
    cfg = cfg.with_(gains={**cfg.gains, "Theta1": 11})
    _check_against(drv, p, "main", cfg, 2)
    # scenario: initial state, torque limit, noise, control period
    _select(drv, "case", "3")
    cfg = cfg.with_(case=3)
    _check_against(drv, _plotted(drv), "main", cfg, 2)
    # the disturbance scale: the worker rewrites the grid's disturbance column when it
    # changes (and only then), so a change and the way back are each simulate's run
    _type(drv, "disturbance_scale", "0.5")
    _check_against(drv, _plotted(drv), "main", cfg.with_(disturbance_scale=0.5), 2)
    _type(drv, "disturbance_scale", "1.0")
    _check_against(drv, _plotted(drv), "main", cfg, 2)
    # a saturating, then a sampled and noisy run: there the last-bit differences of the two
    # libms grow as a 1-ulp change of q0 does (docs/explore.md: up to about 1e-4 rad)
    _type(drv, "torque_limit", "30")
    cfg = cfg.with_(torque_limit=30.0)
    _check_against(drv, _plotted(drv), "main", cfg, 2, atol=1e-3)
    _type(drv, "noise_q", "0.0001")
    _select(drv, "control_period", "0.002")
    cfg = cfg.with_(noise_q=1e-4, control_period=0.002)
    assert _js(drv, "return document.getElementById('command').value") == to_command(cfg)[0]
    _check_against(drv, _plotted(drv), "main", cfg, 2, atol=1e-3)
    # compare: another controller at its default gains on the same scenario
    _type(drv, "torque_limit", "")
    _type(drv, "noise_q", "0.0")
    _select(drv, "control_period", "continuous")
    _select(drv, "compare", "ctc")
    cfg = cfg.with_(torque_limit=None, noise_q=0.0, control_period=None)
    p = _plotted(drv)
    _check_against(drv, p, "main", cfg, 2)
    _check_against(drv, p, "compare", ExploreConfig(controller="ctc", case=3), 2)
    legend = _js(drv, "return Array.from(document.querySelectorAll('#plot_error .u-legend .u-series')).map(e => e.textContent)")
    assert legend == ["joint 1", "joint 2", "ctc, joint 1", "ctc, joint 2"]  # only the lines that exist


def test_a_pinned_configuration_is_compared_as_simulate_runs_it(drv, paper_url):
    """Pin the current configuration, change gains: the comparison is the pinned run (from the
    worker's cache after its first run, and run again once the cache has let it go), the main
    line the new one; both held to simulate."""
    _open(drv, paper_url)
    _act(drv, "document.getElementById('pin').click();")
    pinned = _cfg_now()
    assert _js(drv, "return document.getElementById('compare').value") == "pinned"
    p = _plotted(drv)
    _check_against(drv, p, "main", pinned, 2)
    _check_against(drv, p, "compare", pinned, 2)
    # more new runs than the cache holds (4): the pinned run is let go and run again, and the
    # copies of later runs reuse the arrays of the runs let go
    for k in range(7):
        value = 0.651 + 0.01 * k
        _type(drv, "gain_alpha5", f"{value:.3f}")
        if k in (0, 6):
            p = _plotted(drv)
            _check_against(drv, p, "main", _cfg_now(gains={"alpha5": value}), 2)
            _check_against(drv, p, "compare", pinned, 2)
    legend = _js(drv, "return Array.from(document.querySelectorAll('#plot_error .u-legend .u-series')).map(e => e.textContent)")
    assert legend == ["joint 1", "joint 2", "pinned ftnsm, joint 1", "pinned ftnsm, joint 2"]


def test_runs_that_stop_early_report_as_simulate(drv, paper_url):
    """A run that fails at its first step (a gain of 1e200: the torque is not finite) and one
    that diverges at its first sample (noise of 1e6 rad on q): the status where they stopped,
    the metrics as fixedtime.metrics.summarize gives them, nothing plotted past the stop."""
    _open(drv, paper_url)
    _type(drv, "gain_a1[0]", "1e200")
    cfg = _cfg_now(gains={"a1[0]": 1e200})
    res, _ = run_config(cfg)
    assert res.status == "non-finite" and res.t_stop == 0.0
    assert _js(drv, "return document.getElementById('status').textContent").endswith("non-finite at the first step (t = 0 s)")
    _check_metrics(drv, res)
    assert all(v is None for v in _plotted(drv)["main"]["e0"])
    _type(drv, "gain_a1[0]", "1.6")
    _type(drv, "noise_q", "1e6")
    cfg = _cfg_now(noise_q=1e6)
    res, _ = run_config(cfg)
    assert res.status == "diverged" and res.t.size == 1
    assert _js(drv, "return document.getElementById('status').textContent").endswith("diverged at t = 0.000 s")
    _check_metrics(drv, res)
    _check_against(drv, _plotted(drv), "main", cfg, 2)


def test_errors_sit_beside_their_input_and_nothing_runs(drv, paper_url):
    _open(drv, paper_url)
    before = _js(drv, "return window.__ft.requested")
    for text in ("abc", "", "1e999", "0x10"):
        _js(drv, """const e = document.getElementById('gain_alpha3'); e.value = arguments[0];
                    e.dispatchEvent(new Event('input', {bubbles: true}));""", text)
        msg = _js(drv, "return document.getElementById('err_gain_alpha3').textContent")
        assert msg and (f'"{text}"' in msg if text else "empty" in msg), msg
        field = _js(drv, "return document.getElementById('gain_alpha3').closest('.field').className")
        assert "invalid" in field
        assert _js(drv, "return document.getElementById('status').dataset.state") == "error"
    assert _js(drv, "return window.__ft.requested") == before  # never run on a bad or emptied field
    # a rule between two gains: beside the input that was changed, with the dataclass's words
    _type(drv, "gain_alpha3", "0.9")
    _js(drv, """const e = document.getElementById('gain_Theta2'); e.value = '9';
                e.dispatchEvent(new Event('input', {bubbles: true}));""")
    msg = _js(drv, "return document.getElementById('err_gain_Theta2').textContent")
    assert "Theta1 must be an odd integer greater than Theta2" in msg and '"9"' in msg
    assert _js(drv, "return window.__ft.requested") == before + 1
    # an option rule (FTNSM: implicit needs a sampled controller)
    _js(drv, """const e = document.getElementById('gain_Theta2'); e.value = '7';
                e.dispatchEvent(new Event('change', {bubbles: true}));""")
    _wait(drv, lambda: _done(drv) >= before + 2)
    _js(drv, """const e = document.getElementById('option_discretization'); e.value = 'implicit';
                e.dispatchEvent(new Event('change', {bubbles: true}));""")
    assert "control period" in _js(drv, "return document.getElementById('err_control_period').textContent")
    # a crafted select value is put back, not run
    n = _js(drv, "return window.__ft.requested")
    _js(drv, """const e = document.getElementById('option_uv'); const o = document.createElement('option');
                o.value = 'evil'; e.append(o); e.value = 'evil'; e.dispatchEvent(new Event('change'));""")
    assert _js(drv, "return document.getElementById('option_uv').value") == "linear"
    assert _js(drv, "return window.__ft.requested") == n


def test_the_module_refuses_crafted_rows_the_page_never_sends(drv, paper_url):
    """Rows posted to a worker directly, past the page's checks (as a crafted page could):
    the WebAssembly entry point refuses each with its reason, and still runs a good job."""
    _open(drv, paper_url)
    got = drv.execute_async_script("""const done = arguments[arguments.length - 1];
        const good = job(FT.current, D.N);
        const w = new Worker("worker.js"), out = {}, cases = [];
        const crafted = (name, edit) => { const j = job(FT.current, D.N); edit(j); j.key = ""; cases.push([name, j]); };
        crafted("option", (j) => { j.spec[j.spec.length - 2 * D.n - ctrl(FT.current.controller).n_state - 1] = 99; });
        crafted("law", (j) => { j.spec[2] = 123; });
        crafted("row", (j) => { j.spec[17] += 1; });
        crafted("horizon", (j) => { j.spec[5] = 2 * D.N; j.N = 2 * D.N; });
        crafted("period", (j) => { j.spec[9] = 0; });
        cases.push(["good", { ...good, key: "" }]);
        let k = 0;
        w.onmessage = (ev) => {
          const m = ev.data;
          if (m.type === "ready") { next(); return; }
          if (m.type === "plot" || m.type === "error") { out[cases[k][0]] = m.type === "error" ? m.error : "ran"; k++; next(); }
        };
        function next() {
          if (k === cases.length) { w.terminate(); done(out); return; }
          w.postMessage({ type: "run", id: k, main: cases[k][1], compare: null, full: false, dt: D.dt,
                          buckets: D.run.buckets, metrics: D.metrics });
        }
        w.postMessage({ type: "init", wasm: "engine.wasm", grid: D.grid.file, rows: D.grid.rows, n: D.n });""")
    assert got == {"option": "an option code is outside the law's table",
                   "law": "the engine does not know this plant, model or law",
                   "row": "joints, states or a row length do not fit the law",
                   "horizon": "a run setting is out of range",
                   "period": "a run setting is out of range",
                   "good": "ran"}, got


def test_running_state_and_stale_marks(drv, paper_url):
    _open(drv, paper_url)
    state = _js(drv, """const e = document.getElementById('gain_alpha4'); e.value = '0.7';
        e.dispatchEvent(new Event('input', {bubbles: true}));
        return [document.getElementById('status').dataset.state,
                ['command', 'bound', 'metrics'].map(id => document.getElementById(id).classList.contains('stale'))];""")
    assert state == ["running", [True, True, True]]
    n = _js(drv, "return window.__ft.requested")
    _wait(drv, lambda: _done(drv) >= n)
    assert _js(drv, "return ['command', 'bound', 'metrics'].map(id => document.getElementById(id).classList.contains('stale'))") \
        == [False, False, False]
    assert _js(drv, "return document.getElementById('status').dataset.state") == "ok"


@pytest.mark.parametrize("width", [1280, 800])
def test_layout_fits_the_window(drv, paper_url, width):
    drv.set_window_size(width, 900)
    try:
        _open(drv, paper_url)
        _select(drv, "compare", "anftsmc")
        sw, cw = _js(drv, "return [document.documentElement.scrollWidth, document.documentElement.clientWidth]")
        assert sw == cw, f"page {sw} px wide in a {cw} px window"
        cut = _js(drv, """const w = document.documentElement.clientWidth;
            return Array.from(document.querySelectorAll('#page *')).filter(e => e.getClientRects().length &&
                e.getBoundingClientRect().right > w + 0.5).map(e => e.id || e.className || e.tagName).slice(0, 5);""")
        assert cut == []
        tops = _js(drv, "return ['plot_error', 'plot_torque'].map(id => document.getElementById(id).getBoundingClientRect().top)")
        assert (tops[0] == tops[1]) == (width >= 900)  # two columns of plots, or one below ~900 px
        # the legends sit outside the data (below each plot)
        below = _js(drv, """return Array.from(document.querySelectorAll('.plot')).every(p => {
            const over = p.querySelector('.u-over').getBoundingClientRect(), leg = p.querySelector('.u-legend');
            return !leg || leg.getBoundingClientRect().top >= over.bottom; });""")
        assert below
        shots = os.environ.get("FIXEDTIME_EXPLORE_SCREENSHOT")
        if shots:
            h = _js(drv, "return document.documentElement.scrollHeight")
            drv.set_window_size(width, h + 120)
            time.sleep(0.3)
            drv.save_screenshot(str(Path(shots) / f"explore-{width}.png"))
    finally:
        drv.set_window_size(1280, 900)


# ---- the Panda ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def panda_url(tmp_path_factory):
    pytest.importorskip("pinocchio")
    from fixedtime.explore import write_static

    cfg = ExploreConfig(robot=RobotSpec("panda"))
    folder = write_static(tmp_path_factory.mktemp("panda"), cfg)
    srv, url = _serve(folder)
    yield url
    srv.shutdown()
    srv.server_close()


@pytest.mark.parametrize("page", ["paper", "panda"])
def test_wasm_engine_equals_native_for_every_controller(drv, page, request):
    url = request.getfixturevalue(f"{page}_url")
    _open(drv, url)
    robot = RobotSpec("panda") if page == "panda" else None
    n = 7 if robot else 2
    model = ExploreConfig(robot=robot).robot_setup()[0].model if robot else None
    offered = _js(drv, "return [...document.getElementById('controller').options].map((o) => o.value)")
    # every law that runs on the page's model, and only those (a law says so through its class)
    assert offered == [c.name for c in registry.families() if model is None or c.supports(model)]
    for cls in registry.families():
        if model is not None and not cls.supports(model):
            continue
        if _js(drv, "return document.getElementById('controller').value") != cls.name:
            _select(drv, "controller", cls.name)
        cfg = ExploreConfig(controller=cls.name, robot=robot)
        res = _check_against(drv, _plotted(drv), "main", cfg, n)
        assert _js(drv, "return document.getElementById('command').value") == to_command(cfg)[0]
        if robot is not None and cls.name == "ftnsm":
            _check_metrics(drv, res)
            # a robot's disturbance: none at scale 0, and back (the column rewritten each time)
            for scale in (0.0, 2.0):
                _type(drv, "disturbance_scale", str(scale))
                _check_against(drv, _plotted(drv), "main", cfg.with_(disturbance_scale=scale), n)
            _type(drv, "disturbance_scale", "1.0")


# ---- latency ------------------------------------------------------------------------------------------
def _native_once(cfg):
    """The bare fixedtime.simulate time of ``cfg`` [ms] (the explorer's own ``run_config``:
    the setup built from the configuration, then simulate)."""
    t0 = time.perf_counter()
    run_config(cfg)
    return (time.perf_counter() - t0) * 1e3


def _p95(xs):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(np.ceil(0.95 * len(xs))) - 1)]


def test_latency(drv, paper_url, request):
    """Input to redraw (p95), drag-preview frames, and page load to first plot, with the bare
    fixedtime.simulate time of the same case measured here in the same run."""
    load = os.getloadavg()
    first = []
    for _ in range(3):
        _open(drv, paper_url)
        first.append(_js(drv, "return window.__ft.firstPlotMs"))
    # a distinct value at every input: the worker keeps the last runs, and a value typed again
    # would be drawn from there without running the engine. After each input is drawn (the
    # page idle), the same case runs natively here: the two are timed in turn, so that a
    # change of the shared machine's speed falls on both.
    full, native = [], []
    for k in range(42):
        value = f"{0.601 + 0.001 * k:.3f}"
        _type(drv, "gain_alpha5", value)
        full.append(_js(drv, "return window.__ft.latencies.at(-1)"))
        native.append(_native_once(ExploreConfig(gains={"alpha5": float(value)})))
    preview = []
    for k in range(12):
        _slide(drv, "gain_phi1", 11 + 2 * k, release=False)
        preview.append(_js(drv, "return window.__ft.latencies.at(-1).ms"))
    _slide(drv, "gain_phi1", 9)
    full, native = full[2:], native[2:]  # the first runs: the module's code still tiering up
    frame = [float(x["ms"]) for x in full]
    drawn = [float(x["drawnMs"]) for x in full]
    # where a full run's time goes: the module's run, the worker's job until the plot message
    # (run, envelope), the message's arrival at the page, the plots drawn, the next frame
    keys = ("engineMs", "workerMs", "recvMs", "drawnMs", "ms")
    split = {k: statistics.median(float(x[k]) for x in full) for k in keys}
    slowest = [{k: round(float(x[k]), 1) for k in keys} for x in sorted(full, key=lambda x: -float(x["ms"]))[:3]]
    nat = statistics.median(native)
    out = {"load_avg": load, "cpus": os.cpu_count(), "paper_split_median_ms": split, "paper_slowest_ms": slowest,
           "paper": {"p95_ms": _p95(frame), "median_ms": statistics.median(frame),
                     "drawn_p95_ms": _p95(drawn), "drawn_median_ms": statistics.median(drawn),
                     "native_ms": nat, "native_p95_ms": _p95(native), "inputs": len(frame),
                     "p95_over_native": _p95(frame) / nat, "drawn_p95_over_native": _p95(drawn) / nat,
                     "p95_over_native_p95": _p95(frame) / _p95(native),
                     # each input's time over the native run timed right after it: a change of
                     # the machine's speed between the two halves of the test cancels out
                     "paired_ratio_p95": _p95([a / b for a, b in zip(frame, native)]),
                     "paired_ratio_median": statistics.median(a / b for a, b in zip(frame, native)),
                     "drawn_paired_ratio_p95": _p95([a / b for a, b in zip(drawn, native)]),
                     "frame_ms": [round(x, 1) for x in frame], "native_each_ms": [round(x, 2) for x in native]},
           "preview": {"p95_ms": _p95(preview[2:]), "median_ms": statistics.median(preview[2:])},
           "first_plot_ms": {"median": statistics.median(first), "max": max(first)}}
    try:
        panda = request.getfixturevalue("panda_url")
    except pytest.skip.Exception:
        panda = None
    if panda:
        robot = RobotSpec("panda")
        _open(drv, panda)
        pl, pn = [], []
        for k in range(7):
            value = f"{0.601 + 0.001 * k:.3f}"
            _type(drv, "gain_alpha5", value)
            pl.append(_js(drv, "return window.__ft.latencies.at(-1).ms"))
            pn.append(_native_once(ExploreConfig(robot=robot, gains={"alpha5": float(value)})))
        out["panda"] = {"p95_ms": _p95(pl[1:]), "median_ms": statistics.median(pl[1:]),
                        "native_ms": statistics.median(pn[1:])}
    out["load_avg_after"] = os.getloadavg()
    print("explorer latency:", json.dumps(out))
    path = os.environ.get("FIXEDTIME_EXPLORE_LATENCY")
    if path:
        Path(path).write_text(json.dumps(out, indent=1) + "\n")
    # the figures, with room for a loaded CI machine (docs/explore.md has the measured ones)
    assert out["paper"]["p95_ms"] <= max(2 * out["paper"]["native_ms"], 100) * 3
    assert out["preview"]["p95_ms"] <= 50 * 3
    assert out["first_plot_ms"]["median"] <= 1500 * 3
    if panda:
        assert out["panda"]["p95_ms"] <= 2 * out["panda"]["native_ms"] * 3
