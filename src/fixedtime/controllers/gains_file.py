"""Gains files: a flat TOML table ``controller = "..."`` then ``gain = value``.

``fixedtime tune`` writes them (``best_gains_<controller>.toml``) and
the ``simulate`` command reads them (its gains-file option); both go through these two
functions, which need nothing beyond the controllers themselves.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np

from .._io import input_path, write_text
from .factory import _lookup, controller_names, make_controller

__all__ = ["read_gains_toml", "write_gains_toml"]


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_gains_toml(path, controller: str, gains: dict, comment: str = "") -> Path:
    """Write ``gains`` ({name: value}) of ``controller`` as a gains file (atomically)."""
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines.append(f"controller = {_toml_value(controller)}")
    for k, v in gains.items():
        lines.append(f"{k} = {_toml_value(v)}")
    write_text(path, "\n".join(lines) + "\n")
    return Path(path)


def read_gains_toml(path, controller: str | None = None):
    """(controller, {gain: value}) from a gains file written by :func:`write_gains_toml`.

    The file must be a flat table; ``controller`` (if given) must match its
    ``controller`` key. Values are checked by building the controller on the
    paper's nominal arm (on an n-joint arm when per-joint lists have n != 2 entries,
    as a robot's gains do)."""
    path = input_path(path, "gains file")
    if not path.is_file():
        raise FileNotFoundError(f"gains file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"gains file {str(path)!r} is not valid TOML: {exc}") from exc
    if not data:
        raise ValueError(f"gains file {str(path)!r} is empty: it needs a controller = \"...\" line and "
                         "gain = value lines (fixedtime tune writes such files)")
    name = data.pop("controller", controller)
    names = controller_names()
    if name is None:
        raise ValueError(f"gains file {str(path)!r} has no 'controller' key; add e.g. controller = \"ftnsm\"")
    if name not in names:
        raise ValueError(f"gains file {str(path)!r}: unknown controller {name!r}; available: {', '.join(names)}")
    if controller is not None and name != controller:
        raise ValueError(f"gains file {str(path)!r} holds {name} gains, not {controller} gains")
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ValueError(f"gains file {str(path)!r} must be a flat table of gain = value; nested tables: {nested}")
    gains = {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}
    # a TOML string is text: only an option takes one (j_coeff = "printed"); a gain written
    # Gamma = "0.02" would otherwise pass as a number (make_controller parses the strings
    # of the command line)
    options = _lookup(name)[0].OPTIONS
    quoted = [k for k, v in gains.items() if k not in options
              and (isinstance(v, str) or (isinstance(v, tuple) and any(isinstance(x, str) for x in v)))]
    if quoted:
        k = quoted[0]
        raise ValueError(f"gains file {str(path)!r}: {k} = {data[k]!r} is text (in quotes), but {k} is a number "
                         f"of {name}; write it without quotes, e.g. {k} = "
                         + (f"{data[k].strip()}" if isinstance(data[k], str) else "[1.5, 1.5]"))
    from ..plants import NLinkPlanarArm, TwoLinkArm

    # per-joint lists of n != 2 entries (a robot's gains): check them on an n-joint arm
    n = max((len(v) for k, v in gains.items() if isinstance(v, tuple) and k != "h0"), default=2)
    model = TwoLinkArm.paper_nominal() if n == 2 else NLinkPlanarArm.uniform(n)
    make_controller(name, model, dict(gains))  # raises ValueError naming a bad gain
    return name, gains
