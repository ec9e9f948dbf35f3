"""The package as a whole: the public namespace, and no import circles."""

from __future__ import annotations

import ast
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import fixedtime as ft

ROOT = pathlib.Path(ft.__file__).parent


def test_import_fixedtime_is_enough_for_the_documented_names():
    for name in ("paper_case", "make_controller", "RunOptions", "Status", "simulate", "simulate_batch",
                 "RealTimeController", "Result", "BatchResult", "PinocchioRobot", "metrics", "bounds", "robots"):
        assert name in ft.__all__ and hasattr(ft, name), name
    assert ft.metrics.rms_error is not None and ft.bounds.__name__ == "fixedtime.bounds"
    s = ft.paper_case(2)
    np.testing.assert_array_equal(s.q0, [1.0, -0.5])  # Table 1 case 2
    assert type(ft.make_controller("ftnsm", s.model, {"Gamma": 0.02})) is ft.AdaptiveFTNSM


def test_import_fixedtime_does_not_import_pinocchio_or_the_studies():
    code = ("import sys, fixedtime as ft; ft.PinocchioRobot; "
            "print(sorted(m for m in ('pinocchio', 'fixedtime.metrics', 'fixedtime.bounds', 'fixedtime.studies', "
            "'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def _module_name(path):
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


#: compiled modules of the package: leaves of the graph (the C engine imports nothing of fixedtime)
COMPILED = ("fixedtime._engine",)


def import_graph():
    """{module: set of fixedtime modules it imports anywhere in its body}."""
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    modules.update({name: None for name in COMPILED})
    graph = {}
    for mod, path in modules.items():
        if path is None:
            graph[mod] = set()
            continue
        pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("fixedtime")}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg.split(".")
                    base = base[:len(base) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target.startswith("fixedtime"):
                    continue
                for a in node.names:  # "from . import x" imports the submodule x
                    sub = f"{target}.{a.name}"
                    deps.add(sub if sub in modules else target)
        graph[mod] = {d for d in deps if d in modules and d != mod}
    return graph


def _reaches(graph, a, b):
    seen, todo = set(), [a]
    while todo:
        m = todo.pop()
        if m == b:
            return True
        if m not in seen:
            seen.add(m)
            todo.extend(graph.get(m, ()))
    return False


@pytest.mark.parametrize("a,b", [
    ("fixedtime.simulate", "fixedtime._pyloop"),
    ("fixedtime.paper", "fixedtime.plants.pinocchio"),
    ("fixedtime.commands.simulate", "fixedtime.commands.robustness"),
])
def test_the_named_circles_are_gone(a, b):
    g = import_graph()
    assert not (_reaches(g, a, b) and _reaches(g, b, a)), (a, b)


def test_core_modules_import_no_command_and_sit_on_no_circle():
    g = import_graph()
    core = ["fixedtime.simulate", "fixedtime.batch", "fixedtime.realtime", "fixedtime.options",
            "fixedtime.status", "fixedtime.results", "fixedtime.paper", "fixedtime.robots",
            "fixedtime.disturbances", "fixedtime.references", "fixedtime.scenarios",
            "fixedtime.controllers.base", "fixedtime.controllers.ftnsm", "fixedtime.controllers.factory",
            "fixedtime.controllers.gains_file", "fixedtime.plants.pinocchio", "fixedtime.plants.twolink"]
    for m in core:
        assert not any(d.startswith("fixedtime.commands") for d in g[m]), m
        for d in g[m]:
            assert not _reaches(g, d, m), f"{m} -> {d} -> ... -> {m}"


def test_the_robot_helpers_live_in_fixedtime_robots_only():
    """No shim of the unreleased 0.1's old names: the robot helpers are in
    fixedtime.robots, the joint disturbance in fixedtime.disturbances."""
    import fixedtime.plants.pinocchio as pinocchio_module

    for name in ("robot_disturbance", "robust_gain_scale", "scaled_gain_settings", "robot_case",
                 "JointDisturbance", "no_such_name"):
        assert not hasattr(pinocchio_module, name), name
    assert ft.robots.robot_case and ft.disturbances.JointDisturbance


def test_reference_keywords_are_q_ref_and_the_old_names_are_gone():
    s = ft.paper_case(1)
    for ctrl in (ft.AdaptiveFTNSM(model=s.model), ft.ANFTSMC(model=s.model)):
        q, dq = s.q0, np.array([0.1, -0.2])
        qr, dqr, ddqr = s.reference(0.3)
        new = ctrl.sliding_variable(q, dq, q_ref=qr, dq_ref=dqr)
        np.testing.assert_array_equal(new, ctrl.sliding_variable(q, dq, qr, dqr))
        ddq = np.array([0.5, 0.4])
        np.testing.assert_array_equal(ctrl.sliding_derivative(q, dq, ddq, q_ref=qr, dq_ref=dqr, ddq_ref=ddqr),
                                      ctrl.sliding_derivative(q, dq, ddq, qr, dqr, ddqr))
        with pytest.raises(TypeError, match="qd"):
            ctrl.sliding_variable(q, dq, qd=qr, dqd=dqr)


# ---- the floors of docs/design.md ----------------------------------------------------------
DESIGN = ROOT.parents[1] / "docs" / "design.md"


def design_floors(text=None):
    """{room: floor} from the floor table of docs/design.md: a room is a module or package
    of fixedtime (``_io.py`` -> ``fixedtime._io``, ``plants/`` -> ``fixedtime.plants``,
    ``studies/tuning`` -> ``fixedtime.studies.tuning``) or the compiled module it names;
    ``c/`` and ``_ext/`` (C sources) are left out."""
    import re

    text = DESIGN.read_text(encoding="utf-8") if text is None else text
    section = text.split("## The floors, from the bottom", 1)[1].split("\n\n", 2)[1]
    rooms = {}
    for line in section.splitlines():
        m = re.match(r"\|\s*(\d+),[^|]*\|([^|]*)\|", line)
        if not m:
            continue
        floor = int(m.group(1))
        for name in re.findall(r"`([^`]+)`", m.group(2)):
            if name.startswith("fixedtime."):
                rooms[name] = floor
            elif name not in ("c/", "_ext/"):
                rooms["fixedtime." + name.removesuffix(".py").rstrip("/").replace("/", ".")] = floor
    return rooms


def room_of(module, rooms):
    """The room holding ``module``: itself, the package above it, or (for a package whose
    rooms are its subpackages, ``fixedtime.studies``) the lowest room inside it."""
    parts = module.split(".")
    for k in range(len(parts), 1, -1):
        if ".".join(parts[:k]) in rooms:
            return ".".join(parts[:k])
    inside = [r for r in rooms if r.startswith(module + ".")]
    return min(inside, key=rooms.get) if inside else None


def floor_violations(graph, rooms):
    """What breaks the table's rules: a module in no room, an import of a higher floor, a
    study importing another study, a command importing another command. The package
    root (``fixedtime``: the re-exports and ``__version__``) stands outside the floors."""
    bad = []
    for mod in sorted(graph):
        if mod == "fixedtime":
            continue
        room = room_of(mod, rooms)
        if room is None:
            bad.append(f"{mod}: in no room of the table")
            continue
        for dep in sorted(graph[mod]):
            if dep == "fixedtime":
                continue
            droom = room_of(dep, rooms)
            if droom is None:
                continue  # reported as a module of its own
            if rooms[droom] > rooms[room]:
                bad.append(f"{mod} (floor {rooms[room]}) imports {dep} (floor {rooms[droom]})")
            for peers in ("fixedtime.studies.", "fixedtime.commands."):  # (_name: shared helpers)
                if mod.startswith(peers) and dep.startswith(peers):
                    mine, theirs = mod[len(peers):].split(".")[0], dep[len(peers):].split(".")[0]
                    if mine != theirs and not mine.startswith("_") and not theirs.startswith("_"):
                        bad.append(f"{mod} imports its peer {dep}")
    return bad


def test_imports_follow_the_floors_of_design_md():
    rooms = design_floors()
    assert rooms["fixedtime._validate"] == 0 and rooms["fixedtime._engine"] == rooms["fixedtime._extension"]
    assert rooms["fixedtime.studies.tuning"] == rooms["fixedtime.studies.bench"]
    graph = import_graph()
    assert not floor_violations(graph, rooms), "\n".join(floor_violations(graph, rooms))
    # no import circle anywhere in the package
    for mod in graph:
        for dep in graph[mod]:
            assert not _reaches(graph, dep, mod), f"{mod} -> {dep} -> ... -> {mod}"


def test_the_floor_check_finds_what_it_checks():
    rooms = design_floors()
    graph = {m: set(d) for m, d in import_graph().items()}
    graph["fixedtime.explore.config"].add("fixedtime.commands._run_options")  # up a floor
    graph["fixedtime.studies.bench.study"].add("fixedtime.studies.tuning.objective")  # a peer study
    graph["fixedtime.commands.simulate"].add("fixedtime.commands.robustness")  # a peer command
    graph["fixedtime.brand_new"] = set()  # in no room
    found = "\n".join(floor_violations(graph, rooms))
    for needle in ("explore.config (floor 8) imports fixedtime.commands._run_options (floor 9)",
                   "studies.bench.study imports its peer fixedtime.studies.tuning.objective",
                   "commands.simulate imports its peer fixedtime.commands.robustness",
                   "fixedtime.brand_new: in no room"):
        assert needle in found, (needle, found)
    # the table is read from the page: moving a room up a floor is seen
    text = DESIGN.read_text(encoding="utf-8").replace("| 0, utilities | `_validate.py`, ", "| 0, utilities | ")
    text = text.replace("`commands/` |", "`commands/`, `_validate.py` |", 1)
    assert design_floors(text)["fixedtime._validate"] == 9
    assert floor_violations(import_graph(), design_floors(text))


def test_the_extension_has_one_door():
    """The compiled extension is imported by one module of the package,
    fixedtime._extension, at its top; every other module reaches the engine through
    that module (``_extension.engine``), also at its top: no import of the engine is
    left inside a function (what a JIT-compiled core once needed)."""
    import ast
    from pathlib import Path

    pkg = Path(ft.__file__).resolve().parent
    direct, inside = [], []
    for path in sorted(pkg.rglob("*.py")):
        rel = path.relative_to(pkg).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top = set(map(id, tree.body))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = {a.name for a in node.names}
                mod = node.module or ""
                engine = ("_engine" in names and mod in ("", "fixedtime")) or mod.endswith("_engine")
                door = mod.endswith("_extension") or (mod in ("", "fixedtime") and "_extension" in names)
                if engine and rel != "_extension.py":
                    direct.append(f"{rel}:{node.lineno}")
                if (engine or door) and id(node) not in top:
                    inside.append(f"{rel}:{node.lineno}")
            elif isinstance(node, ast.Import) and any(a.name == "fixedtime._engine" for a in node.names):
                direct.append(f"{rel}:{node.lineno}")
    assert direct == [], direct
    # the thread settings are read lazily by the package's entry and the workers (their
    # import is cheap: the door is loaded with the API); the engine itself never is
    allowed = {"__init__.py", "_workers.py", "studies/certify/chunks.py"}
    assert [x for x in inside if x.split(":")[0] not in allowed] == [], inside
