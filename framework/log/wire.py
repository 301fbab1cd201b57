"""The bytes a selected tick travels in to the log process: pickle, made cheap.

:class:`~.process.ProcessRecorder` pickles every
:class:`~.selection.LoggedTick` on the mission's thread, so the pickling is
part of the log's cost per tick. Python's default pickling of a dataclass
(``copyreg.__reduce_ex__``: a ``__newobj__`` call and a state dict) and of
a small numpy array (its ``__reduce__``, dtype and flags) dominates that cost;
the reducers here send each as its constructor and its fields, a
numeric array as its raw bytes, dtype and shape, and a float64 scalar as
a float (numpy's own reduction of a scalar cost four times as much). The values that come out
are equal to those that went in (an array comes back as a read-only view of
the received bytes), so the log's bytes do not change. bench/log_recording.py
measures both (``send_us_per_tick_*``).
"""

from __future__ import annotations

import copyreg
import dataclasses
import io
import operator
import pickle
from typing import Any

import numpy as np

from ..ticks import LogMessage
from ..world import JointStates, LaserScan, Pose2D
from .selection import LoggedTick


def _array(data: bytes, dtype: str, shape: tuple) -> np.ndarray:
    return np.frombuffer(data, dtype=dtype).reshape(shape)


_RAW_DTYPES: dict[np.dtype, str] = {}
"""The numeric little-endian dtypes seen, each with its ``dtype.str`` (made
anew by numpy at each call: the joint states' two arrays, every tick)."""


def _reduce_array(a: np.ndarray):
    code = _RAW_DTYPES.get(a.dtype)
    if code is None:
        dtype = a.dtype
        if dtype.kind not in "biufc" or dtype.byteorder not in "=|<":
            return a.__reduce_ex__(pickle.HIGHEST_PROTOCOL)  # objects, strings, records: numpy's own way
        code = dtype.str
        if len(_RAW_DTYPES) < 64:
            _RAW_DTYPES[dtype] = code
    return _array, (a.tobytes(), code, a.shape)


def _by_fields(cls: type):
    """A dataclass as ``cls(*fields)`` (every field is an ``__init__`` argument)."""
    get = operator.attrgetter(*(f.name for f in dataclasses.fields(cls)))
    return lambda obj: (cls, get(obj))


_REDUCERS = copyreg.dispatch_table.copy()
_REDUCERS.update({cls: _by_fields(cls) for cls in (LoggedTick, Pose2D, LaserScan, JointStates, LogMessage)})
_F64 = np.float64


def _reduce_f64(x: np.float64):
    """A float64 scalar as ``np.float64(float(x))``: the same bits and type
    back (``float()`` boxes the double as it is), pickled as a float; numpy's
    own reduction (its dtype and raw bytes) cost about four times as much
    (the pose estimate's three scalars, every tick: 5 -> 1.2 us a pose)."""
    return _F64, (float(x),)


_REDUCERS.update(
    {
        np.ndarray: _reduce_array,
        np.float64: _reduce_f64,
        # numpy's own reduction for float32 (a float32 nan's bits are kept,
        # which a round trip through a Python float would not promise)
        np.float32: operator.methodcaller("__reduce__"),
    }
)


def dumps(obj: Any) -> bytes:
    """``pickle.dumps(obj)`` with the reducers above (``pickle.loads`` reads it)."""
    buf = io.BytesIO()
    pickler = pickle.Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL)
    pickler.dispatch_table = _REDUCERS
    pickler.dump(obj)
    return buf.getvalue()
