"""The explorer in a real headless Chromium (Selenium).

Needs the explore extra (bokeh, selenium) and Debian's ``chromium`` and
``chromium-driver``; skipped where they are missing. It starts
``fixedtime explore`` on a free port, moves gains, and checks the page's
plotted data and metrics against ``fixedtime.simulate`` run here for the
same settings. Set FIXEDTIME_EXPLORE_SCREENSHOT=docs/img/explore.png to
refresh the documentation's screenshot.
"""

import contextlib
import html
import json
import os
import shlex
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("bokeh")
webdriver = pytest.importorskip("selenium.webdriver")

from fixedtime import cli, metrics, paper
from fixedtime.bounds import theorem1_bound
from fixedtime.controllers.factory import make_controller
from fixedtime.controllers.ftnsm import FTNSMGains
from fixedtime.results import Result
from fixedtime.simulate import simulate
from fixedtime.studies.tuning import read_gains_toml

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")
if os.environ.get("CI") and not (CHROMIUM and DRIVER):  # CI installs them: never pass by skipping there
    raise RuntimeError("the browser tests need Debian's chromium and chromium-driver (apt-get install)")
pytestmark = pytest.mark.skipif(not (CHROMIUM and DRIVER),
                                reason="needs Debian's chromium and chromium-driver (apt-get install)")

SRC = str(Path(__file__).resolve().parents[2] / "src")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def _explore(*flags):
    """``fixedtime explore --no-browser [flags]`` on a free port: yields (url, first page)."""
    port = _free_port()
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "fixedtime", "explore", "--port", str(port), "--no-browser",
                             *flags], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.time() + 900  # generous: the server starts and runs its first simulation (slow on a busy machine)
        page = None
        while time.time() < deadline and proc.poll() is None:
            try:
                page = urllib.request.urlopen(url, timeout=30).read().decode()
                break
            except OSError:
                time.sleep(0.5)
        assert page is not None, f"the explorer did not start: {proc.stdout.read() if proc.poll() is not None else ''}"
        yield url, page
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture(scope="module")
def server():
    with _explore() as served:
        yield served


@pytest.fixture(scope="module")
def browser(server):
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1480,1160",
              "--force-device-scale-factor=1", "--disable-gpu"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    drv.set_script_timeout(120)
    try:
        drv.get(server[0])
        _wait_run(drv, 0)
        yield drv
    finally:
        drv.quit()


# ---- page access ----------------------------------------------------------------------------------
def _model(name):
    return f"Bokeh.documents[0].get_model_by_name({json.dumps(name)})"


def _run_number(drv):
    return drv.execute_script(f"""
        if (!(window.Bokeh && Bokeh.documents.length)) return -1;
        const s = {_model('status')};
        if (!s) return -1;
        const m = s.text.match(/data-run='(\\d+)'/);
        return m ? parseInt(m[1]) : -1;""")


def _wait_run(drv, after, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        k = _run_number(drv)
        if k > after:
            return k
        time.sleep(0.05)
    raise AssertionError(f"no new run after #{after} within {timeout} s")


#: the page's plots, by model name
PLOTS = ["plot_error", "plot_error_log", "plot_torque", "plot_sigma", "plot_adaptive"]


def _set(drv, name, value):
    """Set a widget's value in the page (as a user's input does) and wait for the rerun; returns
    (run number, milliseconds from the input until the page shows the new run: its status line
    and the plots drawn with the new data, whichever comes last, then the next animation frame).
    A value the widget already holds triggers no rerun: an error here, so that a test that means
    to change something cannot wait forever (or pass) on a no-op."""
    current = drv.execute_script(f"return {_model(name)}.value")
    if current == value:
        raise AssertionError(f"{name} already holds {value!r}: setting it reruns nothing; pick another value")
    before = _run_number(drv)
    ms = drv.execute_async_script(f"""
        const done = arguments[arguments.length - 1];
        const doc = Bokeh.documents[0];
        const status = {_model('status')};
        // each plot's view notes when it last drew (once per page; a plot draws in an animation frame
        // after its data arrives, possibly after the status line)
        const views = {json.dumps(PLOTS)}.map(n => Bokeh.index.find_one(doc.get_model_by_name(n)));
        for (const v of views) {{
            if (!v.__fixedtime_paint) {{
                const paint = v.paint.bind(v);
                v.__fixedtime_paint = true;
                v.paint = () => {{ paint(); v.__fixedtime_painted = performance.now(); }};
            }}
        }}
        const data = {_model('main_data')};
        let t_data = null;
        const listen = () => {{ t_data = performance.now(); }};
        data.change.connect(listen);
        const t0 = performance.now();
        {_model(name)}.value = {json.dumps(value)};
        function drawn() {{  // every shown plot drew after the new data came (or no data came: an error)
            return t_data === null || views.every(v => !v.model.visible || (v.__fixedtime_painted || 0) >= t_data);
        }}
        function poll() {{
            const m = status.text.match(/data-run='(\\d+)'/);
            if (m && parseInt(m[1]) > {before} && drawn()) {{
                data.change.disconnect(listen);
                requestAnimationFrame(() => done(performance.now() - t0));
            }}
            else {{ setTimeout(poll, 2); }}
        }}
        poll();""")
    return _run_number(drv), ms


def _column(drv, source, col):
    """A column of a page's data source, exactly (JS numbers as their shortest round-trip strings,
    so that inf and nan survive the trip)."""
    vals = drv.execute_script(f"return Array.from({_model(source)}.data[{json.dumps(col)}]).map(String)")
    return np.array([float(v) for v in vals], dtype=float)


def _text(drv, name, attr="text"):
    return drv.execute_script(f"return {_model(name)}.{attr}")


def _paper_run(settings, case=1):
    s = paper.paper_case(case)
    ctrl = make_controller("ftnsm", s.model, settings)
    return simulate(s.plant, ctrl, s.reference, q0=s.q0, dq0=s.dq0, t_final=paper.T_FINAL, dt=paper.DT,
                    disturbance=s.disturbance), ctrl


# ---- tests ------------------------------------------------------------------------------------------
def test_every_asset_is_served_locally(server, browser):
    url, page = server
    assert "cdn.bokeh.org" not in page and "cdn." not in page
    resources = browser.execute_script("return performance.getEntriesByType('resource').map(r => r.name)")
    assert resources, "the page loaded no resource"
    assert all(r.startswith(url) or r.startswith(url.replace("http", "ws")) for r in resources), resources
    scripts = browser.execute_script("return Array.from(document.scripts).map(s => s.src).filter(s => s)")
    assert scripts and all(s.startswith(url) for s in scripts), scripts


def test_odd_gains_cannot_be_even(browser):
    for name in FTNSMGains.ODD:
        start, step = browser.execute_script(f"const m = {_model('gain_' + name)}; return [m.start, m.step]")
        assert start % 2 == 1 and step == 2, name  # every position of the slider is an odd integer


def test_moving_gains_reruns_and_shows_what_simulate_gives(browser, tmp_path, capsys):
    k1, ms1 = _set(browser, "gain_Theta1", 11)
    k2, ms2 = _set(browser, "gain_alpha3", 1.3)
    assert k2 > k1
    print(f"input -> redraw: {ms1:.0f} ms (Theta1 slider), {ms2:.0f} ms (alpha3 field); "
          f"server: {_text(browser, 'timing')}")
    res, ctrl = _paper_run({"Theta1": 11, "alpha3": 1.3})
    # the plots draw the samples k of a min/max envelope: each drawn value is simulate's at k ...
    k = _column(browser, "main_data", "k").astype(int)
    assert k[0] == 0 and k[-1] == res.t.size - 1 and (np.diff(k) > 0).all()
    np.testing.assert_array_equal(_column(browser, "main_data", "t"), res.t[k])
    for i in range(2):
        e = _column(browser, "main_data", f"e{i + 1}")
        tau = _column(browser, "main_data", f"tau{i + 1}")
        np.testing.assert_array_equal(e, res.error[k, i])
        np.testing.assert_array_equal(tau, res.tau[k, i])
        np.testing.assert_array_equal(_column(browser, "main_data", f"x{i}"), res.controller_state[k, i])
        # ... the drawn line keeps the run's extremes, and no gap between drawn samples exceeds 60 ms
        for full, drawn in ((res.error[:, i], e), (res.tau[:, i], tau)):
            assert drawn.max() == full.max() and drawn.min() == full.min()
    assert np.diff(res.t[k]).max() <= 0.06 + 1e-9
    np.testing.assert_array_equal(_column(browser, "main_data", "sigma"), res.sigma_norm[k])
    # the metrics shown are fixedtime.metrics' for this run
    shown = [_column(browser, "metrics_values", c).tolist() for c in ("j1", "j2")]
    table = browser.execute_script(f"return {_model('metrics_table')}.data")
    conv = metrics.convergence_time(res, [0.01, 0.001])
    expect = [metrics.rms_error(res), metrics.max_error(res), conv[0], conv[1], metrics.peak_torque(res),
              metrics.control_effort(res), metrics.total_variation_rate(res), metrics.high_frequency_rms(res)]
    for r, e in enumerate(expect):
        for j in range(2):
            assert shown[j][r] == pytest.approx(float(e[j]), rel=1e-12, abs=0), (table["metric"][r], j)
            shown_text = f"{float(e[j]):.4g}" if np.isfinite(e[j]) else "never"
            assert table[f"j{j + 1}"][r] == shown_text
    page_table = _text(browser, "metrics")
    assert all(f">{c}<" in page_table for c in table["j1"] + table["j2"])
    _, total = theorem1_bound(ctrl.gains, 2)
    assert f"{total:.3f} s" in _text(browser, "bound")
    # "Copy as command": the line shown, run through the CLI, gives the same run
    _click(browser, "copy_command")
    line = browser.execute_script("return window.__fixedtime_copied || null")
    assert line == _text(browser, "command", "value")
    assert "--set Theta1=11" in line and "--set alpha3=1.3" in line
    out = tmp_path / "run.npz"
    assert cli.main(shlex.split(line)[1:] + ["--out", str(out)]) == 0, capsys.readouterr()
    np.testing.assert_array_equal(Result.load(out).q, res.q)
    # "Download gains": the file the button saves is what simulate --gains reads
    _click(browser, "download_gains")
    text = browser.execute_script("return window.__fixedtime_downloaded || null")
    assert text, "the download button produced no file"
    path = tmp_path / "gains.toml"
    path.write_text(text)
    name, table = read_gains_toml(path, "ftnsm")
    assert table["Theta1"] == 11 and table["alpha3"] == 1.3
    np.testing.assert_array_equal(make_controller("ftnsm", None, table).gains.as_array(2), ctrl.gains.as_array(2))


def _click(drv, name):
    """Click a Bokeh button by its model name: a real click on its <button> inside Bokeh's shadow DOM."""
    drv.execute_script(f"""
        const m = {_model(name)};
        const v = Bokeh.index.find_one(m);
        v.shadow_el.querySelector('button').click();""")


def test_rule_violation_shows_the_error_and_no_stale_plot(browser):
    _set(browser, "gain_Theta1", 5)  # Theta1 must exceed Theta2 = 7
    with pytest.raises(ValueError) as ref:
        FTNSMGains(Theta1=5, alpha3=1.3)
    err = _text(browser, "error")
    assert html.escape(str(ref.value)) in err
    assert "plots and metrics cleared" in err
    assert "data-kind='error'" in _text(browser, "status")
    for col in ("t", "e1", "tau1", "sigma", "x0"):
        assert _column(browser, "main_data", col).size == 0, col
    assert all(v == "" for v in browser.execute_script(f"return {_model('metrics_table')}.data.j1"))
    assert _text(browser, "command", "value") == ""
    # back to a valid gain: plots return
    _set(browser, "gain_Theta1", 11)
    assert _column(browser, "main_data", "k")[-1] == paper.T_FINAL / paper.DT
    assert _text(browser, "error") == ""


def test_divergence_is_reported(browser):
    _set(browser, "controller", "anftsmc")
    _set(browser, "option_sign_convention", "printed")  # the printed parentheses: positive feedback
    status = _text(browser, "status")
    assert "data-kind='warn'" in status and "diverged" in status
    _set(browser, "option_sign_convention", "standard")
    assert "data-kind='ok'" in _text(browser, "status")
    _set(browser, "controller", "ftnsm")


def test_compare_overlay_and_screenshot(browser, tmp_path):
    # back to the paper's gains where an earlier test moved them (run alone, this test starts there)
    for name, value in (("gain_Theta1", 9), ("gain_alpha3", 0.9)):
        if _text(browser, name, "value") != value:
            _set(browser, name, value)
    _, ms = _set(browser, "compare", "ctc")
    s = paper.paper_case(1)
    ref = simulate(s.plant, make_controller("ctc", s.model, {}), s.reference, q0=s.q0, t_final=paper.T_FINAL,
                   dt=paper.DT, disturbance=s.disturbance)
    kc = _column(browser, "compare_data", "k").astype(int)
    np.testing.assert_array_equal(_column(browser, "compare_data", "e1"), ref.error[kc, 0])
    got = _column(browser, "metrics_values", "c1").tolist()
    assert got[0] == pytest.approx(float(metrics.rms_error(ref)[0]), rel=1e-12)
    shown = _text(browser, "metrics")
    assert "compare 1" in shown and f">{float(metrics.rms_error(ref)[0]):.4g}<" in shown
    print(f"input -> redraw with a comparison: {ms:.0f} ms")
    browser.execute_script(f"{_model('log_scale')}.active = true")
    time.sleep(1.0)
    shot = tmp_path / "explore.png"
    browser.set_window_size(1480, 1160)
    browser.save_screenshot(str(shot))
    assert shot.stat().st_size > 20_000
    dest = os.environ.get("FIXEDTIME_EXPLORE_SCREENSHOT")
    if dest:
        shutil.copyfile(shot, dest)


def test_robot_page(browser, tmp_path, capsys):
    """One more page load: ``explore --robot panda`` (7 joints), a gain moved, the plotted data, the
    metrics and the copied command against simulate on the same robot setup. Runs last: the page
    the other tests use is gone after it."""
    pytest.importorskip("pinocchio")
    from fixedtime import robots

    t_final = 6.0
    with _explore("--robot", "panda", "--disturbance", "0.5", "--t-final", str(t_final)) as (url, _):
        browser.get(url)
        _wait_run(browser, 0, timeout=300)
        k1, ms = _set(browser, "gain_alpha3", 2.0)
        print(f"robot page, input -> redraw: {ms:.0f} ms; server: {_text(browser, 'timing')}")
        s = robots.robot_case("panda", disturbance_scale=0.5)
        n = s.plant.n_dof
        res = simulate(s.plant, make_controller("ftnsm", s.model, {"alpha3": 2.0}), s.reference, q0=s.q0,
                       dq0=s.dq0, t_final=t_final, dt=paper.DT, disturbance=s.disturbance)
        k = _column(browser, "main_data", "k").astype(int)
        assert k[-1] == res.t.size - 1
        for i in range(n):
            np.testing.assert_array_equal(_column(browser, "main_data", f"e{i + 1}"), res.error[k, i])
            np.testing.assert_array_equal(_column(browser, "main_data", f"tau{i + 1}"), res.tau[k, i])
            shown = _column(browser, "metrics_values", f"j{i + 1}")
            assert shown[0] == pytest.approx(float(metrics.rms_error(res)[i]), rel=1e-12, abs=0)
        assert _text(browser, "metrics").count("<th>joint ") == n
        line = _text(browser, "command", "value")
        assert "--robot panda" in line and "--set alpha3=2" in line  # 2 or 2.0: the page sends a JS number
        out = tmp_path / "robot.npz"
        assert cli.main(shlex.split(line)[1:] + ["--out", str(out)]) == 0, capsys.readouterr()
        np.testing.assert_array_equal(Result.load(out).q, res.q)
        _set(browser, "compare", "ctc")
        time.sleep(1.0)
        shot = tmp_path / "explore_robot.png"
        browser.save_screenshot(str(shot))
        assert shot.stat().st_size > 20_000
        dest = os.environ.get("FIXEDTIME_EXPLORE_ROBOT_SCREENSHOT")
        if dest:
            shutil.copyfile(shot, dest)
