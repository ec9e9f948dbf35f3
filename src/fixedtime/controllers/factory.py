"""Build controllers by name from plain settings (CLI ``--set``, scenario files, gain files).

``make_controller("ftnsm", model, {"j_coeff": "printed", "Gamma": 0.02})``:
each key is either an option of the controller (``OPTIONS``, e.g. ``j_coeff``)
or a field of its gains dataclass (e.g. ``Gamma``, ``a1``). Unknown names and
bad values raise ``ValueError`` listing what is allowed.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields, replace

from . import registry


class _Families(Mapping):
    """{name: (controller class, gains class)}, read live from the registry."""

    def __getitem__(self, name):
        if not registry.is_registered(name):
            raise KeyError(name)
        cls = registry.lookup(name)
        return cls, cls.GAINS

    def __iter__(self):
        return iter(registry.names())

    def __len__(self):
        return len(registry.names())


#: {name: (controller class, gains class)} of every registered controller (a view of the registry)
CONTROLLERS = _Families()


def controller_names():
    return registry.names()


def settable_names(name: str) -> dict:
    """{setting name: description of what it accepts} for controller ``name``."""
    return registry.lookup(name).settable_names()


def _lookup(name):
    cls = registry.lookup(name)
    return cls, cls.GAINS


def parse_value(text: str):
    """'3' -> 3, '0.5' -> 0.5, '1.6,1.7' -> (1.6, 1.7), anything else stays a string."""
    if isinstance(text, (int, float, list, tuple)):
        return tuple(text) if isinstance(text, list) else text
    s = str(text).strip()
    if "," in s:
        return tuple(parse_value(p) for p in s.split(",") if p.strip())
    for conv in (int, float):
        try:
            return conv(s)
        except ValueError:
            pass
    return s


def make_controller(name: str, model=None, settings: dict | None = None):
    """Controller ``name`` on the nominal ``model`` with ``settings`` applied."""
    cls, gcls = _lookup(name)
    settings = dict(settings or {})
    allowed = settable_names(name)
    unknown = sorted(set(settings) - set(allowed))
    if unknown:
        raise ValueError(f"unknown setting(s) {unknown} for controller {name!r}; allowed: "
                         + ", ".join(f"{k} ({v})" for k, v in allowed.items()))
    gain_names = {f.name for f in fields(gcls)}
    gains = {k: parse_value(v) for k, v in settings.items() if k in gain_names}
    opts = {}
    for k, v in settings.items():
        if k in gain_names:
            continue
        v = parse_value(v)
        if k in cls.OPTIONS and v not in cls.OPTIONS[k]:
            raise ValueError(f"{name} option {k} must be one of {'|'.join(cls.OPTIONS[k])}; got {v!r}")
        opts[k] = v
    # the class's own default gains (a variant of a family may change them), with the settings applied
    f = getattr(cls, "__dataclass_fields__", {}).get("gains")
    default = f.default if f is not None and isinstance(f.default, gcls) else None
    try:
        g = replace(default, **gains) if default is not None else gcls(**gains)
    except TypeError as exc:
        raise ValueError(f"bad gain value for {name}: {exc}") from exc
    kwargs = {"gains": g, **opts}
    if model is not None:
        kwargs["model"] = model
    return cls(**kwargs)
