"""The MCAP log of a run: :class:`McapRecorder` writes it, :class:`LogReader`
reads it back without the simulator (replay, report); :class:`ProcessRecorder`
does the writing in a child process, off the tick's critical path."""

from .process import ProcessRecorder
from .reader import LogReader, open_log
from .recorder import McapRecorder

__all__ = ["McapRecorder", "ProcessRecorder", "LogReader", "open_log"]
