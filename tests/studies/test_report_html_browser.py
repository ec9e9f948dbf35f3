"""REPORT.html in a real headless Chromium at 1,280 px and 800 px: the page is exactly
as wide as the window (no sideways scrolling), the claims table has one coloured verdict
cell per claim and reading and fits the window at both widths, every part of the
metrics table fits at 1,280 px, each claim's detail is a collapsible block that its
row's link opens, and every figure is shown at least at the width it was drawn for, so
that its smallest text (measured from matplotlib's text sizes when it was written) is
at least 8 pt on the page. A screenshot of each width is taken.

Needs selenium (the ``explore`` extra) and Debian's ``chromium`` and
``chromium-driver``; skipped locally where they are missing, failed in CI (``CI``
set) so that CI never passes by skipping.
"""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if os.path.exists("/usr/bin/chromedriver") else None)
VERDICTS = {"holds", "partly", "fails", "borderline"}


def _need_browser():
    missing = []
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing.append("selenium (pip install -e '.[explore]')")
    if not (CHROMIUM and DRIVER):
        missing.append("chromium and chromium-driver (apt-get install)")
    if missing:
        msg = "needs " + ", ".join(missing)
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    from fixedtime.studies import reproduce as R

    out = tmp_path_factory.mktemp("report")
    data = R.run(R.ReproduceSettings(t_final=2.0, timing_repeats=1))
    R.write(data, out)
    return out / "REPORT.html", data.metrics


def _driver(width):
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={width},900",
              "--force-device-scale-factor=1", "--disable-gpu", "--hide-scrollbars"):
        opts.add_argument(a)
    return webdriver.Chrome(service=Service(DRIVER), options=opts)


@pytest.mark.slow
@pytest.mark.parametrize("width", [1280, 800])
def test_report_reads_without_sideways_scrolling(report, width, tmp_path):
    _need_browser()
    path, data = report
    drv = _driver(width)
    try:
        drv.get(path.resolve().as_uri())
        inner = drv.execute_script("return window.innerWidth")
        assert inner == width
        page = drv.execute_script("return document.documentElement.scrollWidth")
        assert page == drv.execute_script("return document.documentElement.clientWidth") == inner, \
            f"the page is {page} px wide in a {inner} px window"
        tables = drv.execute_script("""
            return Array.from(document.querySelectorAll('table')).map(t => {
                const w = t.parentElement;
                return {wrapped: w.classList.contains('table-wrap'), head: t.rows[0].cells[0].textContent,
                        cols: t.rows[0].cells.length, table: t.scrollWidth, box: w.clientWidth,
                        boxScroll: w.scrollWidth, overflow: getComputedStyle(w).overflowX};
            });""")
        assert tables, "the report has no table"
        for t in tables:
            assert t["wrapped"] and t["box"] <= inner, t
            if t["table"] > t["box"]:  # a table wider than its box scrolls inside the box
                assert t["overflow"] in ("auto", "scroll") and t["boxScroll"] >= t["table"], t
        claims = [t for t in tables if t["head"] == "#"]
        assert len(claims) == 1 and claims[0]["table"] <= claims[0]["box"], claims
        metrics = [t for t in tables if t["head"] == "run" and t["cols"] >= 9]
        assert len(metrics) == 2 and sum(t["cols"] for t in metrics) == 19 + 1, metrics
        if width >= 1280:
            for t in tables:
                assert t["table"] <= t["box"], f"a table scrolls at {width} px: {t}"
        # one coloured verdict cell per claim and reading
        cells = drv.execute_script("""
            const t = Array.from(document.querySelectorAll('table')).find(t => t.rows[0].cells[0].textContent === '#');
            return Array.from(t.rows).slice(1).map(r => {
                const v = Array.from(r.cells).filter(c => c.classList.contains('verdict'));
                return {n: v.length, text: v.length ? v[0].textContent : '', cls: v.length ? v[0].className : '',
                        bg: v.length ? getComputedStyle(v[0]).backgroundColor : '', reading: r.cells[2].textContent};
            });""")
        assert len(cells) == 2 * len(data["claims"])
        for k, c in enumerate(cells):
            claim = data["claims"][k // 2]
            assert c["n"] == 1 and c["reading"] == ("default", "printed")[k % 2], c
            assert c["text"] == claim[c["reading"]]["verdict"] and c["text"] in VERDICTS, c
            assert f"v-{c['text']}" in c["cls"] and c["bg"] not in ("", "rgba(0, 0, 0, 0)"), c
        # figures: never below the width they were drawn for, so no text under 8 pt
        figs = drv.execute_script("""
            return Array.from(document.querySelectorAll('figure img')).map(i => ({
                shown: i.getBoundingClientRect().width, natural: i.naturalWidth,
                width_in: parseFloat(i.dataset.widthIn), min_pt: parseFloat(i.dataset.minTextPt)}));""")
        assert len(figs) == 15
        for f in figs:
            drawn_px = 96 * f["width_in"]             # CSS px per inch
            assert f["natural"] == round(300 * f["width_in"]), f   # the PNG at 300 dpi
            assert f["min_pt"] >= 8.0 and f["shown"] >= drawn_px - 0.5, f
            assert f["min_pt"] * f["shown"] / drawn_px >= 8.0, f
            assert f["shown"] <= inner, f
        # details: closed until asked for; a claim row's link opens its block
        closed = drv.execute_script("return Array.from(document.querySelectorAll('details')).map(d => d.open)")
        assert len(closed) == len(data["claims"]) and not any(closed)
        drv.find_element("css selector", "a[href='#claim-4-in-detail']").click()
        assert drv.execute_script("return document.getElementById('claim-4-in-detail').closest('details').open")
        assert drv.execute_script("return document.documentElement.scrollWidth") == inner
        shot = tmp_path / f"report_{width}.png"
        drv.execute_script("window.scrollTo(0, 0)")
        assert drv.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
        target = os.environ.get("FIXEDTIME_REPORT_SCREENSHOT_DIR")
        if target:
            shutil.copy(shot, os.path.join(target, shot.name))
    finally:
        drv.quit()
