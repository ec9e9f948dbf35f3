"""Compare the studies' outputs with those of the code before the move (commit 5c0c89d).

Not collected by pytest (it takes minutes): run it by hand,

    python tests/studies/compare_with_original.py WORK_DIR [--commit 5c0c89d]

It exports the original ``src/`` of the commit with ``git archive``, runs the same
four small studies with the original code and with this tree (each in its own
subprocess, ``PYTHONPATH`` pointing at one ``src/``), and compares the numbers:

* reproduce (t_final = 3 s): every metric of metrics.json except wall times,
  bounds.json, and the verdicts of claims 1-5 (claim 6 grades wall times);
* robustness --quick: rows.csv column by column; ``tv`` and ``hf`` are the
  deliberate unifications (TV now max over joints instead of the sum, HF now
  metrics.high_frequency_rms), reported as (old, new) instead of compared;
* certify (200 starts, 20 closed-loop runs, ftnsm and ctc, 5 s): every array of
  certificate.npz;
* tune (ctc, 4 trials, 2-run ensemble, 2 s): the best value, parameters and gains.

Exit status 0 when everything that must agree agrees.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RUNS = {
    "repro": ["reproduce", "--t-final", "3"],
    "rob": ["robustness", "--quick"],
    "cert": ["certify", "--samples", "200", "--closed-loop-samples", "20", "--t-final", "5", "--configs",
             "ftnsm,ctc", "--chunk-size", "10", "--executor", "none", "--no-figures"],
    "tune": ["tune", "--controller", "ctc", "--trials", "4", "--ensemble", "2", "--t-final", "2", "--transient", "1",
             "--quiet"],
}
#: robustness columns whose definition changed on purpose
UNIFIED = ("tv", "hf")


def run_all(src, out):
    env = dict(os.environ, PYTHONPATH=str(src))
    for name, args in RUNS.items():
        if (out / name / ".done").exists():
            continue
        subprocess.run([sys.executable, "-m", "fixedtime", *args, "--out", str(out / name)], env=env, check=True,
                       stdout=subprocess.DEVNULL)
        (out / name / ".done").write_text("")


def close(a, b, rtol=1e-12):
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if math.isnan(a) and math.isnan(b):
            return True
        return a == b or abs(a - b) <= rtol * max(abs(a), abs(b))
    return a == b


def walk(a, b, path, skip, bad):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in skip:
                continue
            if k not in a or k not in b:
                bad.append(f"{path}/{k}: only in {'new' if k in b else 'old'}")
                continue
            walk(a[k], b[k], f"{path}/{k}", skip, bad)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            walk(x, y, f"{path}[{i}]", skip, bad)
    elif not close(a, b):
        bad.append(f"{path}: old {a!r}, new {b!r}")


def compare(old, new):
    bad, changed = [], {}
    # reproduce
    jo, jn = (json.loads((d / "repro" / "metrics.json").read_text()) for d in (old, new))
    walk(jo["runs"], jn["runs"], "metrics.json/runs", {"wall_time"}, bad)
    walk(jo["bounds"], jn["bounds"], "metrics.json/bounds", set(), bad)
    for co, cn in zip(jo["claims"], jn["claims"]):
        if co["id"] == 6:
            continue
        for rd in ("default", "printed"):
            walk(co[rd], cn[rd], f"claims/{co['id']}/{rd}", set(), bad)
    walk(*(json.loads((d / "repro" / "bounds.json").read_text()) for d in (old, new)), "bounds.json", set(), bad)
    # robustness
    ro, rn = (list(csv.DictReader((d / "rob" / "rows.csv").open())) for d in (old, new))
    if len(ro) != len(rn):
        bad.append(f"rows.csv: {len(ro)} rows before, {len(rn)} after")
    for i, (a, b) in enumerate(zip(ro, rn)):
        for k in a:
            if k in UNIFIED:
                fa, fb = float(a[k] or "nan"), float(b[k] or "nan")
                if not close(fa, fb):
                    changed.setdefault(k, []).append((a["factor"], a["series"], a["value"], a["variant"], a["seed"],
                                                      fa, fb))
            elif a[k] != b[k]:
                bad.append(f"rows.csv row {i} {k}: old {a[k]!r}, new {b[k]!r}")
    # certify
    with np.load(old / "cert" / "certificate.npz") as fo, np.load(new / "cert" / "certificate.npz") as fn:
        if set(fo.files) != set(fn.files):
            bad.append(f"certificate.npz arrays differ: {sorted(set(fo.files) ^ set(fn.files))}")
        for k in sorted(set(fo.files) & set(fn.files)):
            if k == "settings":
                walk(json.loads(str(fo[k])), json.loads(str(fn[k])), "certificate.npz/settings", set(), bad)
            elif not np.array_equal(fo[k], fn[k], equal_nan=True):
                bad.append(f"certificate.npz/{k} differs")
    # tune
    so, sn = (json.loads((d / "tune" / "study_ctc.json").read_text()) for d in (old, new))
    walk(so, sn, "study_ctc.json", {"storage", "median_trial_time_s"}, bad)
    go, gn = ((d / "tune" / "best_gains_ctc.toml").read_text() for d in (old, new))
    if go != gn:
        bad.append("best_gains_ctc.toml differs")
    return bad, changed


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("work", type=Path, help="folder for the original source and both outputs (reused if present)")
    ap.add_argument("--commit", default="5c0c89d")
    a = ap.parse_args(argv)
    work = a.work.resolve()
    orig = work / "orig"
    if not (orig / "src" / "fixedtime").is_dir():
        orig.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile() as tar:
            subprocess.run(["git", "-C", str(ROOT), "archive", a.commit, "src"], stdout=tar, check=True)
            tar.seek(0)
            subprocess.run(["tar", "-x", "-C", str(orig)], stdin=tar, check=True)
    run_all(orig / "src", work / "old")
    run_all(ROOT / "src", work / "new")
    bad, changed = compare(work / "old", work / "new")
    for k, rows in changed.items():
        print(f"deliberately changed: robustness {k} in {len(rows)} rows (factor, series, value, variant, seed, old, new):")
        for r in rows:
            print("   ", r)
    print("\n".join(bad) if bad else "every other number agrees")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
