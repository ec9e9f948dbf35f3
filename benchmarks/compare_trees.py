"""Warm speed of two source trees of fixedtime, alternated round by round.

A change that should not cost speed (a refactoring, a new option with its default
off) is checked by running the same measurement on the tree before and after it,
in turn, so that a machine whose speed drifts stretches both sides alike:

    git worktree add --detach /tmp/before <commit>
    python benchmarks/compare_trees.py /tmp/before/src src --rounds 10

A tree's C engine is part of what is measured, so each tree is first built into a
folder of its own (``pip install --no-deps --target``, which runs its CMake build;
a C compiler is needed, about half a minute per tree): the compiled module of the
development install never stands in for a tree's own. A tree that already holds its
compiled module (``fixedtime/_engine*``), or one from before the C engine, is used
as it is. Each round then starts one fresh process per tree, importing that tree's
package only (the editable install's import hook is removed in the child, and the
child checks where ``fixedtime`` came from), that warms up, then measures:

* the thread CPU time of a 30 s paper-case run (case 1, paper gains) for FTNSM,
  CTC and ANFTSMC, median of ``--repeats`` runs each;
* the process CPU time of a 1,000-run, 2 s FTNSM batch on one thread
  (``fixedtime.set_threads(1)``), as ns per sample-step.

The report gives, per line, the median over the rounds of each tree, the ratio of
those medians, and the median and range of the per-round ratios (after / before).
The build and the warm-up are not in any measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

#: the measurement one child process runs (it prints one line of JSON)
_CHILD = r"""
import json, statistics, sys, time
tree = sys.argv[2]
# import the tree's package, not the development install's (its editable import hook)
sys.meta_path[:] = [f for f in sys.meta_path
                    if not type(f).__module__.startswith("_editable") and "fixedtime" not in repr(f)]
sys.path.insert(0, tree)
import fixedtime
if not fixedtime.__file__.startswith(tree):
    sys.exit(f"fixedtime was imported from {fixedtime.__file__}, not from the tree {tree}")
import numpy as np
from fixedtime import simulate, simulate_batch
from fixedtime.controllers.factory import make_controller
from fixedtime.paper import paper_case

repeats = int(sys.argv[1])
s = paper_case(1)
out = {}
for name in ("ftnsm", "ctc", "anftsmc"):
    c = make_controller(name, s.model, {})
    simulate(s.plant, c, s.reference, q0=s.q0, t_final=0.1, disturbance=s.disturbance)
    w = []
    for _ in range(repeats):
        t = time.thread_time()
        simulate(s.plant, c, s.reference, q0=s.q0, t_final=30.0, disturbance=s.disturbance)
        w.append(time.thread_time() - t)
    out[name + " 30 s [ms]"] = 1e3 * statistics.median(w)
if hasattr(fixedtime, "set_threads"):
    fixedtime.set_threads(1)
else:  # a tree from before the C engine: its batch ran on Numba's threads
    import numba
    numba.set_num_threads(1)
c = make_controller("ftnsm", s.model, {})
B, T = 1000, 2.0
q0 = np.tile(np.asarray(s.q0, float), (B, 1)) + np.linspace(-0.05, 0.05, B)[:, None]
simulate_batch(s.plant, c, s.reference, q0=q0[:2], t_final=0.01, window=(0.0, 0.01), disturbance=s.disturbance)
t = time.process_time()
simulate_batch(s.plant, c, s.reference, q0=q0, t_final=T, window=(0.0, T), disturbance=s.disturbance)
out["batch [ns per sample-step]"] = 1e9 * (time.process_time() - t) / (B * T / 1e-3)
print(json.dumps(out))
"""


def _tree(path: str) -> Path:
    p = Path(path).resolve()
    if not (p / "fixedtime" / "__init__.py").is_file():
        raise SystemExit(f"compare_trees: {path!r} is not a source tree (no fixedtime/__init__.py in it); "
                         "pass the folder that holds the fixedtime package, e.g. src")
    return p


def _has_engine_module(tree: Path) -> bool:
    return any((tree / "fixedtime").glob("_engine*.so")) or any((tree / "fixedtime").glob("_engine*.pyd"))


def build(tree: Path, dest: Path) -> Path:
    """The folder to import ``tree``'s fixedtime from: ``tree`` itself when it needs no
    build (its compiled module is in it, or it predates the C engine), else ``dest``
    after building the project around it there."""
    if _has_engine_module(tree) or not (tree / "fixedtime" / "c" / "ft_engine.h").is_file():
        return tree
    root = tree.parent
    if not ((root / "pyproject.toml").is_file() and (root / "CMakeLists.txt").is_file()):
        raise SystemExit(f"compare_trees: {tree} holds the C engine's sources but {root} has no pyproject.toml and "
                         "CMakeLists.txt to build it; pass the src folder of a checkout, or a folder where "
                         "fixedtime is installed")
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(dest),
                           str(root)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"compare_trees: building {root} failed:\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return dest


def measure(tree: Path, repeats: int) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "FIXEDTIME_THREADS")}
    done = subprocess.run([sys.executable, "-c", _CHILD, str(repeats), str(tree)], env=env, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"compare_trees: the measurement failed in {tree}:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def summarise(before: list, after: list) -> list:
    rows = []
    for key in before[0]:
        a = [r[key] for r in before]
        b = [r[key] for r in after]
        ratios = [y / x for x, y in zip(a, b)]
        rows.append({"line": key, "before": statistics.median(a), "after": statistics.median(b),
                     "ratio_of_medians": statistics.median(b) / statistics.median(a),
                     "per_round_median": statistics.median(ratios),
                     "per_round_min": min(ratios), "per_round_max": max(ratios)})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("before", help="source tree before the change (the folder holding fixedtime/)")
    ap.add_argument("after", help="source tree after the change")
    ap.add_argument("--rounds", type=int, default=8, help="alternated rounds (1 to 1000)")
    ap.add_argument("--repeats", type=int, default=5, help="30 s runs per controller and round (1 to 1000)")
    ap.add_argument("--json", metavar="FILE", help="also write every round and the summary as JSON")
    a = ap.parse_args(argv)
    for name in ("rounds", "repeats"):
        if not 1 <= getattr(a, name) <= 1000:
            ap.error(f"--{name} must be a whole number from 1 to 1000, got {getattr(a, name)}")
    sources = (_tree(a.before), _tree(a.after))
    with tempfile.TemporaryDirectory(prefix="fixedtime-compare-") as tmp:
        trees = tuple(build(tree, Path(tmp) / side) for tree, side in zip(sources, ("before", "after")))
        before, after = [], []
        for r in range(a.rounds):
            load = os.getloadavg()[0]
            before.append(measure(trees[0], a.repeats))
            after.append(measure(trees[1], a.repeats))
            print(f"round {r + 1}/{a.rounds} (load average {load:.2f} at its start): before {before[-1]}, "
                  f"after {after[-1]}", flush=True)
    rows = summarise(before, after)
    print("\n| line | before | after | after / before | per-round ratio, median (range) |\n|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['line']} | {r['before']:.1f} | {r['after']:.1f} | {r['ratio_of_medians']:.3f} | "
              f"{r['per_round_median']:.3f} ({r['per_round_min']:.2f}-{r['per_round_max']:.2f}) |")
    if a.json:
        Path(a.json).write_text(json.dumps({"before": str(sources[0]), "after": str(sources[1]),
                                            "rounds": {"before": before, "after": after}, "summary": rows},
                                           indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
