"""Gains files: one flat TOML table, ``controller = "..."`` then gain = value."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

from ..._io import write_text
from ...controllers.factory import CONTROLLERS
from .objective import build_controller

def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_gains_toml(path, controller: str, gains: dict, comment: str = "") -> Path:
    """A flat TOML table: ``controller = "..."`` then gain name = value."""
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines.append(f"controller = {_toml_value(controller)}")
    for k, v in gains.items():
        lines.append(f"{k} = {_toml_value(v)}")
    write_text(path, "\n".join(lines) + "\n")
    return Path(path)


def read_gains_toml(path, controller: str | None = None):
    """(controller, {gain: value}) from a gains file written by :func:`write_gains_toml`.

    The file must be a flat table; ``controller`` (if given) must match its
    ``controller`` key. Values are checked by building the controller."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"gains file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"gains file {str(path)!r} is not valid TOML: {exc}") from exc
    name = data.pop("controller", controller)
    if name is None:
        raise ValueError(f"gains file {str(path)!r} has no 'controller' key; add e.g. controller = \"ftnsm\"")
    if name not in CONTROLLERS:
        raise ValueError(f"gains file {str(path)!r}: unknown controller {name!r}; available: {', '.join(CONTROLLERS)}")
    if controller is not None and name != controller:
        raise ValueError(f"gains file {str(path)!r} holds {name} gains, not {controller} (controller={name!r} reads it)")
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ValueError(f"gains file {str(path)!r} must be a flat table of gain = value; nested tables: {nested}")
    gains = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    build_controller(name, gains)  # raises ValueError naming a bad gain
    return name, gains


