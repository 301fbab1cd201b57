"""The MCAP log of a run: :class:`McapRecorder` writes it, :class:`LogReader`
reads it back without the simulator (replay, report); :class:`ProcessRecorder`
does the writing in a child process, off the tick's critical path.

The names are imported when first used (PEP 562): a mission process that
only sends its ticks to the log process (:mod:`.process`) never loads the
reader, the encoder or the Foxglove schemas (a tenth of a second of its
start-up); ``from reparto.framework.log import LogReader`` works as before.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .process import ProcessRecorder
    from .reader import LogReader, open_log
    from .recorder import McapRecorder

__all__ = ["McapRecorder", "ProcessRecorder", "LogReader", "open_log"]

_HOME = {"ProcessRecorder": "process", "LogReader": "reader", "open_log": "reader", "McapRecorder": "recorder"}


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    globals()[name] = value
    return value
