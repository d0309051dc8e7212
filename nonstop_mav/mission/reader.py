"""Reading a mission's YAML tree: _Reader, which walks it and collects one line per problem
(`path: reason`), the value helpers the sections share (connection strings, numbers given as
text, how a wrong value is described) and _parse_dataclass, which overrides a frozen
dataclass's fields from a mapping within bounds set by each field's name and unit."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import fields
from typing import Any

import numpy as np

from ..mavlink.conventions import parse_udp_endpoint

class _Reader:
    """Collects one line per problem while walking the YAML tree."""

    def __init__(self) -> None:
        self.errors: list[str] = []

    def err(self, path: str, msg: str) -> None:
        self.errors.append(f"{path}: {msg}")

    def section(self, d: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> dict | None:
        if not isinstance(d, dict):
            self.err(path, f"must be a mapping, got {_kind(d)}")
            return None
        for k in d:
            if k not in required and k not in optional:
                self.err(f"{path}.{k}" if path else str(k), f"unknown key (expected one of: {', '.join(required + optional)})")
        for k in required:
            if k not in d:
                self.err(f"{path}.{k}" if path else k, "missing")
        return d

    def number(self, d: dict, key: str, path: str, *, default: Any = ..., gt=None, ge=None, lt=None, le=None, integer=False):
        p = f"{path}.{key}" if path else key
        if key not in d:
            return None if default is ... else default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.err(p, f"must be {'an integer' if integer else 'a number'}, got {_kind(v)}")
            return None
        if integer and not isinstance(v, int):
            self.err(p, f"must be an integer, got {v!r}")
            return None
        if not math.isfinite(v):
            self.err(p, f"must be finite, got {v!r}")
            return None
        for bound, ok, word in ((gt, lambda: v > gt, ">"), (ge, lambda: v >= ge, ">="), (lt, lambda: v < lt, "<"), (le, lambda: v <= le, "<=")):
            if bound is not None and not ok():
                shown = repr(bound) if bound == round(bound, 4) else f"{bound:.4g}"  # 1/3 as 0.3333
                self.err(p, f"must be {word} {shown}, got {v!r}")
                return None
        return v

    def vector(self, v: Any, path: str, size: int | None = 3) -> np.ndarray | None:
        if not isinstance(v, (list, tuple)) or (size is not None and len(v) != size):
            self.err(path, f"must be a list of {size} numbers, got {_kind(v)}")
            return None
        bad = [x for x in v if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x)]
        if bad:
            self.err(path, f"must contain only finite numbers, got {bad[0]!r}")
            return None
        return np.array(v, dtype=float)

    def string(self, d: dict, key: str, path: str, default: Any = ...) -> str | None:
        p = f"{path}.{key}" if path else key
        if key not in d:
            return None if default is ... else default
        if not isinstance(d[key], str) or not d[key]:
            self.err(p, f"must be a non-empty string, got {_kind(d[key])}")
            return None
        return d[key]


def _udpout(r: _Reader, path: str, s: str) -> bool:
    """A connection string the streamer or the telemetry can send to: udpout:HOST:PORT."""
    try:
        kind, _, _ = parse_udp_endpoint(s)
    except ValueError as e:
        r.err(path, str(e))
        return False
    if kind != "udpout":
        r.err(path, f"must be udpout:HOST:PORT (nonstop-mav sends to it), got {s!r}")
        return False
    return True


def _number_or_numeric_string(v: Any) -> float | None:
    """v as a float if it is a number, or a string that is one (not a boolean); else None."""
    if isinstance(v, bool):
        return None
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return None
    return None


def _kind(v: Any) -> str:
    if v is None:
        return "nothing"
    if isinstance(v, bool):
        return f"a boolean ({v})"
    if isinstance(v, (list, tuple)):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, str):
        return f"the string {v!r}"
    return repr(v)


def _parse_dataclass(r: _Reader, d: Any, path: str, base):
    """`base` (a frozen dataclass) with the fields a YAML mapping gives: numbers finite, inside
    the bounds _field_bounds gives by the field's name and unit; nested dataclasses recursively
    ("none" or null only for a field that may be off, one typed `... | None`). Returns None
    (errors recorded) on any problem."""
    if not isinstance(d, dict):
        r.err(path, f"must be a mapping, got {_kind(d)}")
        return None
    flds = {f.name: f for f in fields(base)}
    changes, n_err = {}, len(r.errors)
    for k, v in d.items():
        p = f"{path}.{k}"
        if k not in flds:
            r.err(p, f"unknown key (expected one of: {', '.join(flds)})")
            continue
        cur = getattr(base, k)
        if v is None or (v == "none" and not isinstance(cur, str)):  # a string field may take "none" as a value
            if "None" not in str(flds[k].type):
                r.err(p, f"must be {'a mapping' if dataclasses.is_dataclass(cur) else 'given'}, got {_kind(v)} (it cannot be switched off)")
                continue
            changes[k] = None
        elif dataclasses.is_dataclass(cur) or (cur is None and isinstance(v, dict)):
            cls_base = cur if cur is not None else _optional_default(base, k)
            if cls_base is None:
                r.err(p, "cannot be switched on here")
                continue
            changes[k] = _parse_dataclass(r, v, p, cls_base)
        elif isinstance(cur, tuple):
            vec = r.vector(v, p, size=len(cur))
            changes[k] = None if vec is None else tuple(float(x) for x in vec)
        elif isinstance(cur, str):
            changes[k] = r.string(d, k, path)
        elif isinstance(cur, bool):
            if not isinstance(v, bool):
                r.err(p, f"must be true or false, got {_kind(v)}")
            changes[k] = v
        else:
            if isinstance(v, str) and _number_or_numeric_string(v) is not None:
                r.err(p, f"must be a number, got the string {v!r} (YAML reads 1e6 as text: write 1.0e+6)")
                continue
            x = r.number(d, k, path, **_field_bounds(k))
            changes[k] = None if x is None else (int(x) if isinstance(cur, int) else float(x))
    if len(r.errors) > n_err:
        return None
    try:
        return dataclasses.replace(base, **changes)
    except (ValueError, TypeError, ZeroDivisionError) as e:
        r.err(path, str(e))
        return None


def _field_bounds(name: str) -> dict:
    """The range a world setting may take, from its name and unit: rates above zero, error
    fractions below a third (a 3-sigma draw must not flip a sign), latencies within a second,
    the line's and elastic's sizes within what a small carrier could tow."""
    if name.endswith("_hz"):
        return {"gt": 0.0, "le": 1000.0}
    if name == "link_loss_frac":  # a radio's loss, not an error's size: anything short of a dead link
        return {"ge": 0.0, "lt": 1.0}
    if name.endswith("_frac"):
        return {"ge": 0.0, "le": 1.0 / 3.0}
    if name.endswith("latency_s"):
        return {"ge": 0.0, "le": 1.0}
    special = {"diameter_m": {"gt": 0.0, "le": 0.02}, "mass_kg_per_m": {"ge": 0.0, "le": 0.1},
               "axial_stiffness_n": {"gt": 0.0, "le": 2e5}, "stiffness_length_n": {"gt": 0.0, "le": 2e5},
               "cd_normal": {"ge": 0.0, "le": 3.0}, "cd_tangential": {"ge": 0.0, "le": 0.5},
               "wind_at_20ft_mps": {"ge": 0.0, "le": 30.0}}
    return special.get(name, {"ge": 0.0, "le": 1e6})


def _optional_default(base, name: str):
    """The default instance of an optional nested config that is off in `base` (for a YAML
    mapping that switches it on): the class's own `default_<name>()` if it has one."""
    make = getattr(type(base), f"default_{name}", None)
    return make() if make is not None else None
