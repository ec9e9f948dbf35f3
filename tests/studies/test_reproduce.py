"""``fixedtime reproduce`` on a short horizon: every promised file is written and
the report's tables agree with metrics.json."""

import csv
import json
import math
import re

import pytest

from fixedtime import cli
from fixedtime._report import fmt, from_json_number

FIGURES = ["fig04_tracking.png", "fig05_errors.png", "fig06_control_ctc.png", "fig07_control_anftsmc.png",
           "fig08_control_ftnsm.png", "fig09_tracking_cases.png", "fig10_errors_cases.png",
           "fig04_tracking_printed.png", "fig05_errors_printed.png", "fig08_control_ftnsm_printed.png",
           "fig09_tracking_cases_printed.png", "fig10_errors_cases_printed.png",
           "fig07_anftsmc_printed_divergence.png", "readings_errors.png", "theorem1_check.png"]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("reproduce") / "results"
    assert cli.main(["reproduce", "--t-final", "2", "--out", str(d)]) == 0
    return d


def md_table(md, first_header):
    """Rows (lists of cells) of the Markdown table whose first header cell is ``first_header``."""
    lines = md.splitlines()
    for k, ln in enumerate(lines):
        if ln.startswith("| " + first_header + " |"):
            rows = []
            for row in lines[k + 2:]:
                if not row.startswith("|"):
                    break
                rows.append([c.strip() for c in re.split(r"(?<!\\)\|", row.strip()[1:-1])])
            return [c.strip() for c in ln.strip()[1:-1].split("|")], rows
    raise AssertionError(f"no table starting with {first_header!r}")


def test_every_promised_file_is_written(out):
    for name in ["REPORT.md", "REPORT.html", "metrics.csv", "metrics.json", "bounds.json"] + FIGURES:
        p = out / name
        assert p.is_file() and p.stat().st_size > 0, name
    for name in FIGURES:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / "REPORT.md").read_text()
    for name in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md):
        assert (out / name).is_file()
    html = (out / "REPORT.html").read_text()
    assert html.count("data:image/png;base64,") == len(FIGURES)
    assert not list(out.glob(".*"))          # no temporary files left behind


def test_metrics_table_agrees_with_metrics_json(out):
    data = json.loads((out / "metrics.json").read_text())
    md = (out / "REPORT.md").read_text()
    header, rows = md_table(md, "run")
    assert len(rows) == len(data["runs"])
    keys = [("rms_error", 2), ("max_error", 2), ("convergence_time", 2), ("peak_tau", 2), ("tv_rate", 2),
            ("hf_rms", 2), ("hf_rms_no_dist", 2), ("effort", 2)]
    for row in rows:
        m = data["runs"][row[0]]["metrics"]
        assert row[1] == m["status"]
        vals = []
        for k, _ in keys:
            v = m[k]["0.01"] if k == "convergence_time" else m[k]
            vals.extend(v)
        vals.append(None if m["wall_time"] is None else m["wall_time"] * 1e3)
        assert row[2:] == [fmt(from_json_number(v)) for v in vals], row[0]
        for cell, v in zip(row[2:], vals):      # and the numbers themselves, independently of fmt
            x = from_json_number(v)
            if math.isfinite(x):
                assert float(cell) == pytest.approx(x, rel=1e-3, abs=1e-300)
            else:
                assert cell in ("inf", "n/a")


def test_claims_table_agrees_with_metrics_json(out):
    data = json.loads((out / "metrics.json").read_text())
    md = (out / "REPORT.md").read_text()
    _, rows = md_table(md, "#")
    assert [int(r[0]) for r in rows] == [1, 2, 3, 4, 5, 6]
    for row, c in zip(rows, data["claims"]):
        assert row[3] == f"**{c['default']['verdict']}**" and row[5] == f"**{c['printed']['verdict']}**"
        for rd in ("default", "printed"):
            v = c[rd]
            assert v["verdict"] in ("holds", "fails", "partly", "borderline")
            assert v["rule_verdict"] in ("holds", "fails", "partly") and v["margins"]
            # borderline exactly when a deciding margin is within 10 % (or a spread crosses)
            assert (v["verdict"] == "borderline") == any(m["borderline"] for m in v["margins"])
            assert v["verdict"] in ("borderline", v["rule_verdict"])
            for m in v["margins"]:
                x = from_json_number(m["value"])
                if math.isfinite(x) and "spread" not in m:
                    assert m["borderline"] == (abs(x - m["threshold"]) <= 0.1 * abs(m["threshold"]))
                assert f"vs {fmt(m['threshold'], 4)}" in v["measured"]
    # claim 1's verdict follows from the RMS numbers in metrics.json
    rms = {k: [from_json_number(x) for x in data["runs"][k]["metrics"]["rms_error"]] for k in ("ctc", "anftsmc", "ftnsm")}
    n_ok = sum(rms["ftnsm"][i] < rms["anftsmc"][i] for i in range(2)) + sum(
        rms["anftsmc"][i] < rms["ctc"][i] for i in range(2))
    assert data["claims"][0]["default"]["rule_verdict"] == ("holds" if n_ok == 4 else "fails" if n_ok == 0 else "partly")
    # the bounds in the report are those of bounds.json
    bounds = json.loads((out / "bounds.json").read_text())
    _, brows = md_table(md, "bound")
    assert brows[0][3] == fmt(bounds["theorem1"]["overall"])
    assert brows[1][3] == fmt(bounds["remark2"]["T_a"])
    assert bounds["theorem1_check_norm"] == "2" and "2-norm (as Theorem 1 is stated)" in md
    # claim 6 reads the interleaved repeats: medians of the per-repeat ratios
    w = data["timing"]["walls"]
    assert len(w["ctc"]) == data["timing"]["repeats"] == 9
    med = sorted(a / b for a, b in zip(w["ftnsm"], w["ctc"]))[4]
    assert f"FTNSM/CTC {fmt(med, 3)}" in data["claims"][5]["default"]["measured"]


def test_csv_agrees_with_metrics_json(out):
    data = json.loads((out / "metrics.json").read_text())
    with open(out / "metrics.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 * len(data["runs"])
    for r in rows:
        m = data["runs"][r["run"]]["metrics"]
        j = int(r["joint"]) - 1
        for k in ("rms_error", "peak_tau", "effort", "hf_rms"):
            assert from_json_number(m[k][j]) == pytest.approx(float(r[k]), nan_ok=True)
    assert data["t_final"] == 2.0 and data["window"] == [1.0, 2.0]


def test_unwritable_output_fails_before_computing(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["reproduce", "--t-final", "2", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr()
    assert "cannot write" in err.err and "simulating" not in err.out
