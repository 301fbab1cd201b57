"""Blackboard and parameter values to JSON and back.

The blackboard holds anything a skill writes: numbers, strings, poses,
particle arrays. The log keeps small values exactly and large ones as a
summary, so a 1000-particle array costs a few bytes per tick instead of
24 kB. Tagged objects (``{"__type__": ...}``) carry what JSON cannot:

* ``Pose2D`` -> ``{"__type__": "Pose2D", "x": .., "y": .., "yaw": ..}``
  (decoded back into a :class:`~reparto.framework.world.Pose2D`),
* a non-finite float -> ``{"__type__": "float", "value": "inf"|"-inf"|"nan"}``,
* a numpy array of at most :data:`MAX_EXACT_ELEMENTS` elements ->
  ``{"__type__": "ndarray", "dtype", "shape", "data"}`` (decoded into a list),
  a larger one -> ``{"__type__": "ndarray", "dtype", "shape", "min", "max",
  "mean"}`` (kept as that summary),
* a long list -> ``{"__type__": "list", "len", "head"}`` (first items),
* anything else -> ``{"__type__": "repr", "type", "repr"}`` (truncated repr).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..world import Pose2D

MAX_EXACT_ELEMENTS = 64
"""Arrays and lists up to this many elements are logged exactly."""

MAX_STRING = 2000
"""Strings longer than this are cut (with a note of the full length)."""

_DEPTH = 6


class Summary:
    """A large value already reduced to its JSON form (see :func:`compact`)."""

    __slots__ = ("json",)

    def __init__(self, json_value: Any):
        self.json = json_value

    def __reduce__(self):
        return (Summary, (self.json,))


def compact(value: Any) -> Any:
    """``value``, or, when it is a large array or list, the :class:`Summary`
    that :func:`to_json` would make of it: the same JSON later, a few bytes
    to keep or send now (a 1000-particle array is 24 kB)."""
    if isinstance(value, np.ndarray) and value.size > MAX_EXACT_ELEMENTS:
        return Summary(_array_to_json(value))
    if isinstance(value, (list, tuple)) and len(value) > MAX_EXACT_ELEMENTS:
        return Summary(to_json(value, 1))  # as a value of the blackboard dict
    return value


_AS_IS = frozenset((type(None), bool, int, float, str, Pose2D, np.float64, np.float32))
"""Types :func:`compact` returns as they are (told by one set lookup)."""


def compact_values(values: Mapping[str, Any]) -> dict[str, Any]:
    """``{str(key): compact(value)}`` of a mapping (a tick's blackboard
    writes, every tick): the plain values taken as they are, without a call."""
    return {
        k if type(k) is str else str(k): v if type(v) in _AS_IS else compact(v)  # noqa: E721 - exact types
        for k, v in values.items()
    }


def to_json(value: Any, depth: int = 0) -> Any:
    """A JSON-ready form of one blackboard or parameter value (deterministic)."""
    if isinstance(value, Summary):
        return value.json
    if value is None or isinstance(value, (bool, str)):
        if isinstance(value, str) and len(value) > MAX_STRING:
            return value[:MAX_STRING] + f"...[{len(value)} chars]"
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        return f if math.isfinite(f) else {"__type__": "float", "value": repr(f)}
    if isinstance(value, Pose2D):
        return {"__type__": "Pose2D", "x": to_json(value.x), "y": to_json(value.y), "yaw": to_json(value.yaw)}
    if isinstance(value, np.ndarray):
        return _array_to_json(value)
    if depth >= _DEPTH:
        return repr_value(value)
    if isinstance(value, dict):
        return {str(k): to_json(v, depth + 1) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        if len(value) > MAX_EXACT_ELEMENTS:
            return {"__type__": "list", "len": len(value), "head": [to_json(v, depth + 1) for v in value[:8]]}
        return [to_json(v, depth + 1) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: to_json(getattr(value, f.name), depth + 1) for f in dataclasses.fields(value)}
        return {"__type__": type(value).__name__, **fields}
    if hasattr(value, "name") and hasattr(value, "value") and type(value).__module__.startswith(("py_trees", "enum")):
        return str(value.name)
    return repr_value(value)


def repr_value(value: Any) -> dict:
    """The tagged repr the log keeps of a value it cannot encode (never raises)."""
    try:
        text = repr(value)
    except Exception as exc:  # noqa: BLE001 - a broken __repr__ must not stop the log
        text = f"<{type(value).__name__} object: repr failed: {type(exc).__name__}>"
    return {"__type__": "repr", "type": type(value).__name__, "repr": text[:200]}


_DTYPE_NAMES: dict[np.dtype, str] = {}
"""``str(dtype)`` of the plain numeric dtypes (numpy makes it in Python: a
particle cloud's summary, every tick, paid several microseconds for it)."""


def _dtype_name(dtype: np.dtype) -> str:
    name = _DTYPE_NAMES.get(dtype)
    if name is None:
        name = str(dtype)
        if dtype.kind in "biufc" and dtype.fields is None and len(_DTYPE_NAMES) < 64:
            _DTYPE_NAMES[dtype] = name
    return name


_F64 = np.dtype(np.float64)
_MIN, _MAX, _ADD = np.minimum.reduce, np.maximum.reduce, np.add.reduce


def _f64_summary(a: np.ndarray) -> dict | None:
    """The summary of a plain C-contiguous float64 array (a particle cloud,
    every other tick), or None when its min or max is not finite: the ufuncs
    that ``min()``, ``max()`` and ``mean()`` call, without their Python
    wrappers (``mean()`` of float64 is ``add.reduce / size``, the same bits);
    a finite min and max mean no inf and no nan, so the whole array counts."""
    lo, hi = float(_MIN(a, axis=None)), float(_MAX(a, axis=None))
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return None
    mean = float(_ADD(a, axis=None) / a.size)
    return {
        "__type__": "ndarray",
        "dtype": "float64",
        "shape": list(a.shape),
        "min": lo,
        "max": hi,
        "mean": mean if math.isfinite(mean) else to_json(mean),
    }


def _array_to_json(a: np.ndarray) -> dict:
    dtype = a.dtype
    if (
        type(a) is np.ndarray
        and a.size > MAX_EXACT_ELEMENTS
        and (dtype is _F64 or dtype == _F64)
        and a.flags.c_contiguous
        and (fast := _f64_summary(a)) is not None
    ):
        return fast
    out: dict[str, Any] = {"__type__": "ndarray", "dtype": _dtype_name(dtype), "shape": list(a.shape)}
    if a.size <= MAX_EXACT_ELEMENTS:
        out["data"] = to_json(a.tolist())
    elif dtype.kind in "biuf" and a.size:
        # each reduction once: a finite min and max mean no inf and no nan,
        # so the whole array counts
        whole = dtype.kind != "f" or a.flags.c_contiguous
        lo, hi = (a.min(), a.max()) if whole else (np.nan, np.nan)
        finite = a
        if dtype.kind == "f" and not (whole and np.isfinite(lo) and np.isfinite(hi)):
            finite = a[np.isfinite(a)]  # the finite values only (a strided array: as before)
            if finite.size:
                lo, hi = finite.min(), finite.max()
        if finite.size:
            out["min"] = to_json(float(lo))
            out["max"] = to_json(float(hi))
            out["mean"] = to_json(float(finite.mean()))
    return out


def from_json(value: Any) -> Any:
    """Undo :func:`to_json` where it was lossless (Pose2D, floats, small arrays)."""
    if isinstance(value, list):
        return [from_json(v) for v in value]
    if not isinstance(value, dict):
        return value
    tag = value.get("__type__")
    if tag == "Pose2D":
        return Pose2D(float(from_json(value["x"])), float(from_json(value["y"])), float(from_json(value["yaw"])))
    if tag == "float":
        return float(value["value"])
    if tag == "ndarray" and "data" in value:
        return from_json(value["data"])
    if tag is not None:
        return value
    return {k: from_json(v) for k, v in value.items()}


def dumps(obj: Any) -> bytes:
    """Canonical compact JSON: sorted keys, no NaN, so equal input -> equal bytes.
    A lone surrogate (from a mission's ``"\\ud800"`` or a file name) is
    written as its JSON escape, which reads back as the same string."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False, ensure_ascii=False).encode(
        "utf-8", "backslashreplace"
    )


def utf8_text(text: str) -> str:
    """``text`` that MCAP (UTF-8 strings) can store: lone surrogates as ``\\udcXX``."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


def loads(data: bytes) -> Any:
    return json.loads(data)


def as_logged(value: Any) -> Any:
    """What the log gives back for ``value``: the round trip through the file's JSON."""
    return from_json(loads(dumps(to_json(value))))
