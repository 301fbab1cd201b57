"""The MCAP log of a run: :class:`McapRecorder` writes it, :class:`LogReader`
reads it back without the simulator (replay, report)."""

from .reader import LogReader, open_log
from .recorder import McapRecorder

__all__ = ["McapRecorder", "LogReader", "open_log"]
