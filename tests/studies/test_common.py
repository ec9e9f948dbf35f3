"""The studies' floor: the shared plumbing (fixedtime._report), the shape of
every study, the old import paths, and no study text pointing to files a user
does not have."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import pathlib

import numpy as np
import pytest

from fixedtime import _report as R

SRC = pathlib.Path(__file__).resolve().parents[2] / "src" / "fixedtime"


def test_fmt_matches_python_formatting_and_names_special_values():
    for x in (0.0, 1.0, 123456.789, -2.5e-7, 3.14159):
        assert R.fmt(x) == format(x, ".4g")
        assert R.fmt(x, 3, spec="e") == format(x, ".3e")
        assert R.fmt(x, 1, spec="f") == format(x, ".1f")
    assert R.fmt(np.float32(0.5)) == "0.5"
    assert (R.fmt(None), R.fmt(math.nan), R.fmt(math.inf), R.fmt(-math.inf)) == ("n/a", "n/a", "inf", "-inf")
    assert R.fmt(math.inf, inf="never") == "never"
    assert R.fmt("text") == "text"
    with pytest.raises(ValueError, match="spec"):
        R.fmt(1.0, spec="x")


def test_jsonable_is_strict_json_and_inverts_for_numbers():
    obj = {"a": np.array([1.0, np.inf, -np.inf, np.nan]), "b": np.int64(3), "c": (np.bool_(True), 2.5)}
    text = R.dump_json(obj)
    back = json.loads(text)      # strict JSON: no NaN / Infinity tokens
    assert "NaN" not in text and "Infinity" not in text
    assert back == {"a": [1.0, "inf", "-inf", None], "b": 3, "c": [True, 2.5]}
    vals = [R.from_json_number(v) for v in back["a"]]
    assert vals[:3] == [1.0, math.inf, -math.inf] and math.isnan(vals[3])


def test_md_table_escapes_cell_bars_and_has_one_separator_per_column():
    t = R.md_table(["a", "b"], [[1, "x|y"], [2.5, ""]])
    assert t.splitlines() == ["| a | b |", "|---|---|", "| 1 | x\\|y |", "| 2.5 |  |"]


def test_save_figure_writes_a_png_atomically(tmp_path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    p = R.save_figure(fig, tmp_path / "f.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [x.name for x in tmp_path.iterdir()] == ["f.png"]
    assert not plt.fignum_exists(fig.number)


def test_every_figure_function_holds_the_figure_lock():
    """Matplotlib breaks when two threads lay out figures at once (its mathtext parser is
    shared): every public figure function, found by name in the plotting modules, waits
    for the one lock, and a thread making a figure does wait while another holds it."""
    import importlib
    import threading

    names = []
    for path in sorted((SRC / "plotting").glob("*.py")):
        mod = importlib.import_module(f"fixedtime.plotting.{path.stem}" if path.stem != "__init__" else
                                      "fixedtime.plotting")
        for name, fn in vars(mod).items():
            if name.startswith("plot_") and callable(fn) and fn.__module__ == mod.__name__:
                names.append(name)
                assert getattr(fn, "holds_figure_lock", False), f"{mod.__name__}.{name} does not hold FIGURE_LOCK"
    assert len(names) >= 13

    from fixedtime.plotting import plot_bounds_check

    done = threading.Event()
    figs = []

    def make():
        try:
            figs.append(plot_bounds_check([{"surface": "ftnsm", "z0_norm": 1.0, "time": 1.0, "bound": 2.0,
                                            "tol": 1e-3}]))
        finally:
            done.set()

    with R.FIGURE_LOCK:
        worker = threading.Thread(target=make)
        worker.start()
        assert not done.wait(0.5)       # held off while this thread holds the lock
    assert done.wait(60)
    worker.join()
    assert len(figs) == 1
    import matplotlib.pyplot as plt

    plt.close(figs[0][0])


@pytest.mark.parametrize("name", ["reproduce", "robustness", "certify", "tuning", "bench"])
def test_every_study_has_the_same_shape(name):
    import importlib

    mod = importlib.import_module(f"fixedtime.studies.{name}")
    assert dataclasses.is_dataclass(mod.Settings)
    assert mod.Settings.__dataclass_params__.frozen
    params = inspect.signature(mod.run).parameters
    assert params["executor"].kind is inspect.Parameter.KEYWORD_ONLY
    assert params["progress"].kind is inspect.Parameter.KEYWORD_ONLY
    if name != "tuning":          # tuning writes its study as it goes (Optuna storage); compare writes its own
        assert list(inspect.signature(mod.write).parameters)[:2] in (["data", "out_dir"], ["cert", "out_dir"])


def test_the_studies_are_reached_at_their_own_paths_only():
    """An unreleased 0.1 carries no compatibility modules: each study lives in
    fixedtime.studies.<name>, and the package root holds no copy."""
    import importlib

    from fixedtime.studies.bench import format_report, run_benchmark  # noqa: F401
    from fixedtime.studies.certify import CertifySettings, certify  # noqa: F401
    from fixedtime.studies.reproduce import reproduce  # noqa: F401
    from fixedtime.studies.robustness import SweepConfig, run_sweeps  # noqa: F401
    from fixedtime.studies.tuning import read_gains_toml, tune, write_gains_toml  # noqa: F401

    for old in ("bench", "certify", "report", "robustness", "tuning"):
        with pytest.raises(ModuleNotFoundError):
            importlib.import_module(f"fixedtime.{old}")


def _study_sources():
    files = [SRC / "_report.py", SRC / "metrics.py", SRC / "cli.py"]
    files += sorted((SRC / "studies").rglob("*.py")) + sorted((SRC / "plotting").rglob("*.py"))
    files += [p for p in sorted((SRC / "commands").glob("*.py")) if p.name != "simulate.py"]
    return files


def test_no_study_code_points_to_developer_files():
    for p in _study_sources():
        text = p.read_text()
        for name in ("NOTES.md", "DESIGN.md", "../shared"):
            assert name not in text, f"{p.relative_to(SRC)} names {name}"


def test_nothing_shipped_points_to_developer_files():
    """The package, its tests, examples, benchmarks and docs cite the project's own docs
    (docs/paper-notes.md, docs/design.md), never the development team's notes."""
    root = SRC.parents[1]
    names = ("NOTES.md", "DESIGN.md", "STYLE-EXAMPLES", "../shared")
    found = []
    for folder in ("src", "tests", "examples", "benchmarks", "docs"):
        for p in sorted((root / folder).rglob("*")):
            if p.suffix in (".py", ".md", ".toml", ".c", ".h", ".txt") and p.is_file():
                text = p.read_text(errors="replace")
                found += [f"{p.relative_to(root)}: {n}" for n in names if n in text and p != pathlib.Path(__file__).resolve()]
    for p in [root / "README.md", root / "pyproject.toml"]:
        found += [f"{p.name}: {n}" for n in names if n in p.read_text()]
    assert not found, found


def test_no_command_imports_another_command():
    import ast

    # the shared argument helpers (commands/_*.py) are one floor down, not commands
    cmds = {p.stem for p in (SRC / "commands").glob("*.py") if not p.stem.startswith("_")}
    for p in (SRC / "commands").glob("*.py"):
        tree = ast.parse(p.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1 and node.module in cmds:
                raise AssertionError(f"commands/{p.name} imports commands/{node.module}")


def test_library_errors_do_not_name_cli_flags():
    import re

    for p in _study_sources():
        if "commands" in p.parts or p.name == "cli.py":
            continue
        for m in re.finditer(r"raise \w+\((?:[^()]|\([^()]*\))*\)", p.read_text()):
            assert not re.search(r"--[a-z]", m.group(0)), f"{p.relative_to(SRC)}: {m.group(0)[:80]}"


def _package_imports(package_dir, package):
    """{module: {modules of the same package it imports}}, every import statement counted,
    those inside functions too (a lazy import still ties two modules together)."""
    import ast

    graph = {}
    for path in sorted(package_dir.glob("*.py")):
        name = path.stem
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    deps.add(node.module.split(".")[0])
                else:
                    deps.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith(package + "."):
                deps.add(node.module[len(package) + 1:].split(".")[0])
        graph[name] = {d for d in deps if (package_dir / f"{d}.py").exists() and d != name}
    return graph


def test_certify_modules_form_no_import_circle():
    """studies/certify: no module imports, directly or through others, a module that imports it
    (case / settings, chunks / continuous and study / write once did); the shared data lives
    in certify/data.py, which imports none of them."""
    from pathlib import Path

    import fixedtime.studies.certify as C

    graph = _package_imports(Path(C.__file__).parent, "fixedtime.studies.certify")
    graph.pop("__init__", None)
    assert graph["data"] == set()
    for g in graph.values():
        g.discard("__init__")
    # depth-first search for a cycle, reporting it
    state, stack = {}, []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for d in sorted(graph[m]):
            if state.get(d) == "open":
                raise AssertionError("import circle: " + " -> ".join(stack[stack.index(d):] + [d]))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)
    # the finder sees a circle when there is one
    try:
        graph["data"].add("study")
        state.clear()
        for m in sorted(graph):
            if m not in state:
                visit(m)
    except AssertionError as e:
        assert "data" in str(e)
    else:
        raise AssertionError("the circle finder missed data -> study -> data")


def test_figure_style_never_sets_text_under_8_pt():
    """Every figure module builds on plotting.style: its rc text sizes are >= 8 pt and no module
    sets a smaller size by hand (the reproduction's figures are measured in test_reproduce)."""
    import ast
    from pathlib import Path

    import fixedtime.plotting as P
    from fixedtime.plotting import style

    for k, v in style.RC.items():
        if k.endswith(("size", "fontsize")) and "marker" not in k and isinstance(v, (int, float)):
            assert v >= style.MIN_TEXT_PT, (k, v)
    for path in sorted(Path(P.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.keyword) and node.arg in ("fontsize", "size", "labelsize") \
                    and isinstance(node.value, ast.Constant) and isinstance(node.value.value, (int, float)):
                assert node.value.value >= style.MIN_TEXT_PT, f"{path.name}:{node.lineno} {node.arg}={node.value.value}"
    # and the figure functions of the studies all hold the lock and the journal style
    for mod in (P.certify, P.robustness, P.tuning, P.paper):
        for name in mod.__all__:
            fn = getattr(mod, name)
            if name.startswith("plot_"):
                assert getattr(fn, "holds_figure_lock", False), f"{mod.__name__}.{name}"


def test_style_lookup_is_one_place():
    """One colour, line style and marker per controller, whatever the spelling of its name:
    a family's is its class's PLOT_STYLE, a variant's or surface's the style table's."""
    from fixedtime.controllers import registry
    from fixedtime.plotting.style import CONTROLLER_STYLES, PALETTE, style_of

    def own(name):
        st = registry.lookup(name).PLOT_STYLE
        return (st["color"], st["linestyle"], st["marker"])

    assert style_of("CTC") == style_of("ctc") == own("ctc")
    assert style_of("Adaptive FTNSM") == style_of("FTNSM") == own("ftnsm")
    assert style_of("ANFTSMC") == own("anftsmc")
    assert style_of("FTNSM printed") == CONTROLLER_STYLES["ftnsm_printed"]
    every = list(CONTROLLER_STYLES.values()) + [own(n) for n in ("ctc", "anftsmc", "ftnsm")]
    assert len(set(every)) == len(every)                                   # all distinct
    assert {c for c, _, _ in every} <= set(PALETTE.values())               # Okabe-Ito only
    assert style_of("case 2", 1) != style_of("case 3", 2)
