"""REPORT.html in a real headless Chromium at 1,280 px and 800 px: the page never
runs past the window (wide tables scroll inside their own box), every column of the
metrics table can be reached, and a screenshot of each width is taken.

Needs selenium (the ``explore`` extra) and Debian's ``chromium`` and
``chromium-driver``; skipped locally where they are missing, failed in CI (``CI``
set) so that CI never passes by skipping.
"""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
DRIVER = shutil.which("chromedriver")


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
    return out / "REPORT.html"


@pytest.mark.slow
@pytest.mark.parametrize("width", [1280, 800])
def test_report_fits_the_window_and_wide_tables_scroll_in_their_box(report, width, tmp_path):
    _need_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    opts = Options()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={width},900",
              "--force-device-scale-factor=1", "--disable-gpu"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(DRIVER), options=opts)
    try:
        drv.get(report.resolve().as_uri())
        inner = drv.execute_script("return window.innerWidth")
        page = drv.execute_script("return document.documentElement.scrollWidth")
        assert page <= inner, f"the page is {page} px wide in a {inner} px window"
        tables = drv.execute_script("""
            return Array.from(document.querySelectorAll('table')).map(t => {
                const w = t.parentElement;
                return {wrapped: w.classList.contains('table-wrap'), cols: t.rows[0].cells.length,
                        table: t.scrollWidth, box: w.clientWidth, boxScroll: w.scrollWidth,
                        overflow: getComputedStyle(w).overflowX};
            });""")
        assert tables, "the report has no table"
        for t in tables:
            assert t["wrapped"], t
            assert t["box"] <= inner, t
            if t["table"] > t["box"]:  # a table wider than its box must be reachable by scrolling the box
                assert t["overflow"] in ("auto", "scroll") and t["boxScroll"] >= t["table"], t
        widest = max(tables, key=lambda t: t["cols"])
        assert widest["cols"] >= 19  # the metrics table, every column present
        # the last column of the metrics table can be scrolled into view inside its box
        seen = drv.execute_script("""
            const t = Array.from(document.querySelectorAll('table')).sort((a, b) =>
                b.rows[0].cells.length - a.rows[0].cells.length)[0];
            const w = t.parentElement, last = t.rows[0].cells[t.rows[0].cells.length - 1];
            w.scrollLeft = w.scrollWidth;
            const r = last.getBoundingClientRect(), b = w.getBoundingClientRect();
            return r.right <= b.right + 1 && r.left >= b.left - 1;""")
        assert seen, "the last column of the metrics table cannot be scrolled into view"
        shot = tmp_path / f"report_{width}.png"
        assert drv.save_screenshot(str(shot)) and shot.stat().st_size > 10_000
        target = os.environ.get("FIXEDTIME_REPORT_SCREENSHOT_DIR")
        if target:
            shutil.copy(shot, os.path.join(target, shot.name))
    finally:
        drv.quit()
