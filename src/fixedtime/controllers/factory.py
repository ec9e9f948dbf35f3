"""Build controllers by name from plain settings (CLI ``--set``, scenario files, gain files).

``make_controller("ftnsm", model, {"j_coeff": "printed", "Gamma": 0.02})``:
each key is either an option of the controller (``OPTIONS``, e.g. ``j_coeff``)
or a field of its gains dataclass (e.g. ``Gamma``, ``a1``). Unknown names and
bad values raise ``ValueError`` listing what is allowed.
"""

from __future__ import annotations

from dataclasses import fields

from .anftsmc import ANFTSMC, ANFTSMCGains
from .ctc import ComputedTorque, CTCGains
from .ftnsm import AdaptiveFTNSM, FTNSMGains

CONTROLLERS = {
    "ctc": (ComputedTorque, CTCGains),
    "ftnsm": (AdaptiveFTNSM, FTNSMGains),
    "anftsmc": (ANFTSMC, ANFTSMCGains),
}


def controller_names():
    return tuple(CONTROLLERS)


def settable_names(name: str) -> dict:
    """{setting name: description of what it accepts} for controller ``name``."""
    cls, gcls = _lookup(name)
    out = {}
    for opt, allowed in cls.OPTIONS.items():
        out[opt] = "one of " + "|".join(allowed)
    if cls is AdaptiveFTNSM:
        out["h0"] = "two non-negative numbers 'h1,h2'"
    for f in fields(gcls):
        out[f.name] = "number" + (" or one per joint 'v1,v2,...'" if f.name in getattr(gcls, "PER_JOINT", ())
                                  or name == "ctc" else "")
    return out


def _lookup(name):
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; available: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name]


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
    try:
        g = gcls(**gains)
    except TypeError as exc:
        raise ValueError(f"bad gain value for {name}: {exc}") from exc
    kwargs = {"gains": g, **opts}
    if model is not None:
        kwargs["model"] = model
    return cls(**kwargs)
